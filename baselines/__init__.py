"""Comparison methods, each a small specialisation of ``algorithms/``."""
