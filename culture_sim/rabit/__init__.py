"""The Rabit test-bed: planar arms, their joint correspondence, metrics and behaviours.

Pure mathematics over numpy arrays: nothing here imports Mesa, pandas or any layer above.
"""
