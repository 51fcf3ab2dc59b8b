"""The thin ROS layer: parameter declaration, QoS, stamps, and the process runtime shared by all nodes."""
