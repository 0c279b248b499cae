"""Robustness sweeps: sampling, per-chunk work, the Dask driver, files and summaries."""
