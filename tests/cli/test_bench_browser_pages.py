"""``towfleet bench dashboard --browsers N``: the per-page rates and their medians,
and the flags it refuses (the measurement itself is the benchmark's, not a test's)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cli.bench.browser_pages import PageRates, _rates, summarise

REPO = Path(__file__).resolve().parents[2]


def test_page_rates_are_counts_over_the_time_they_were_counted_in() -> None:
    first = {"messages": 10, "frames": 100, "bytes": 5_000, "t_ms": 1_000.0, "wall_s": 50.0}
    last = {"messages": 160, "frames": 700, "bytes": 505_000, "t_ms": 11_000.0, "wall_s": 60.0}
    assert _rates(first, last) == PageRates(
        scene_updates_per_s=15.0, animation_fps=60.0, kbytes_per_s=50.0
    )


def test_the_summary_is_the_median_over_pages_and_lists_each() -> None:
    rates = [PageRates(14.0, 20.0, 40.0), PageRates(15.0, 5.0, 50.0), PageRates(9.0, 30.0, 45.0)]
    out = summarise(rates)
    assert out["browsers"] == 3
    assert out["browser_scene_updates_per_s_median"] == 14.0
    assert out["browser_animation_fps_median"] == 20.0
    assert out["browser_kbytes_per_s_median"] == 45.0
    assert out["pages"][1] == {"scene_updates_per_s": 15.0, "animation_fps": 5.0}


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--browsers", "9"], "--browsers must be 0..8, got 9"),
        (["--browsers", "1", "--chromium", "no-such-chromium"], "--chromium: no-such-chromium"),
    ],
)
@pytest.mark.slow
def test_bad_browser_flags_are_refused_naming_the_flag(flags: list[str], message: str) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "cli.main", "bench", "dashboard", *flags],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert message in done.stderr and "Traceback" not in done.stderr
