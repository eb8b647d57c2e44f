"""Benchmarks of culture_sim (issue 7): run ``python -m benchmarks``."""
