"""Inference: what settings or rates explain observed data (``culture_sim.inference.nbda``)."""
