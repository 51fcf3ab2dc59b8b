"""ROS-free building blocks shared by both systems of the paper."""
