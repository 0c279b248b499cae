"""Benchmarks (``make bench``): speed ratios against the baselines a user would otherwise use."""
