"""The ICEM paddle foot (paper section III), ROS-free: geometry and H4 modes, terrain, ground, walking
pattern, plant, controller, offline simulation, metrics and figures. See DESIGN.md section 2."""
