"""The numba kernels of the compiled engine (:class:`culture_sim.engine.fast.FastEngine`).

- :mod:`.layout`: the NamedTuples a kernel reads and writes, the key pools' columns;
- :mod:`.geometry`: posing arms, distances between poses;
- :mod:`.library`: exact and loose lookup, the key and action pools;
- :mod:`.scoring`: the least-error candidate of a step, the history window;
- :mod:`.segments`: granularity (segments answered by sequences);
- :mod:`.block`: the block kernel and the fold of a block into the model's windows.
"""
