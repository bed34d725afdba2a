std_msgs/Header header            # stamp: simulation time
LigamentBundle[] bundles
