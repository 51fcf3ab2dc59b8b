"""Modal bilateral teleoperation (paper section II): plants, operator, wall, controller, offline simulation."""
