"""Benchmarks behind ``biped bench``: each prints ratios measured in one run."""
