"""The controller nodes (the package's own logic); the simulated world is in ``sim_nodes``."""
