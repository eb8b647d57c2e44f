"""Inference: what settings or rates explain observed data.

- ``culture_sim.inference.abc``: a scenario's parameters fitted to observed statistics by
  ABC-SMC (``culture-sim infer``, the ``[inference]`` extra);
- ``culture_sim.inference.nbda``: network-based diffusion analysis.
"""
