"""Rerun recording of runs: the only package that imports rerun."""
