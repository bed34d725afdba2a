"""Graph-free bag logic: MCAP I/O, schemas, CDR, comparison, importers, CLI parsing.

Nothing here imports rclpy or generated message modules; messages are rosbags
dataclasses built from schema text.
"""
