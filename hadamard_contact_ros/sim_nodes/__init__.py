"""Simulated hardware and surroundings: the plants, the operator and the environment, as rclpy nodes."""
