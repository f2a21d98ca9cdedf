"""ROS 2 nodes of bag_convert: the replayer and the recorder."""
