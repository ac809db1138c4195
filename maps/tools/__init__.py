"""Generators for the shipped maps: ``python -m maps.tools [--check]`` (from the repo root).

The YAML files under ``maps/`` are this package's output; edit the builders, not the
YAML, and regenerate. ``--check`` exits 1 when a committed file differs.
"""
