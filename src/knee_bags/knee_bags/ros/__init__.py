"""rclpy nodes: the recorder and the player."""
