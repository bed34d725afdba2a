"""A ros2 command for environments where ros2cli is not installed.

ROS 2 Jazzy from PyPI wheels has no ros2cli, launch or rosbag2. This package
supplies the verbs kneesim users need (`run`, `topic`, `node`, `interface`,
`bag`) with the real CLI's syntax and output format. When the real ros2cli is
importable it is used instead, so this never shadows a stock install.
"""
