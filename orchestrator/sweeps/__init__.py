"""Robustness sweeps: many runs of one base run over a parameter set, on Dask (``amb-cosim sweep``)."""
