"""The towfleet console script."""
