"""Benchmarks of culture_sim: run ``python -m benchmarks``."""
