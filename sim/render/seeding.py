"""Seeded random streams: one generator per (seed, stream) pair, any integer seed."""

from __future__ import annotations

import numpy as np

SEED_MODULUS = 2**64  # SeedSequence wants non-negative words; fold any int into them


def rng_for(seed: int, stream: int) -> np.random.Generator:
    """The generator of ``stream`` under ``seed`` (streams are independent)."""
    return np.random.default_rng([seed % SEED_MODULUS, stream])
