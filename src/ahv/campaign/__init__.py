"""Monte Carlo robustness campaigns (serial, process pool, Dask)."""
