"""kneesim runs as rosbag2 MCAP bags: record, replay, recover, import, compare."""
