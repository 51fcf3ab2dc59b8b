"""The controller nodes (the package's own logic); the simulated world is in ``hadamard_contact_ros.sim_nodes``."""
