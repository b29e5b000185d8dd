"""Benchmarks behind ``biped bench`` (each prints figures measured in one run)."""
