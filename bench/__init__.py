"""Benchmarks of hadamard_contact_ros (not tests): ``python -m bench.run_all --out bench/results/summary.json``."""
