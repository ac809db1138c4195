"""Suite-wide test settings."""

from __future__ import annotations

from hypothesis import settings

# Property tests check behaviour, not speed: hypothesis's per-example deadline (200 ms) is a
# timing assertion that a loaded 2-core machine fails at random. Speed lives in `towfleet bench`.
settings.register_profile("towfleet", deadline=None)
settings.load_profile("towfleet")
