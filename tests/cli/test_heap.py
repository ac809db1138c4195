"""``settle_heap``: a started process's heap frozen, young collections less often."""

from __future__ import annotations

import json
import subprocess
import sys

PROBE = """
import gc, json
from cli.heap import YOUNG_THRESHOLD, settle_heap
keep = [[k] for k in range(50_000)]  # what start-up builds and keeps (lists are tracked)
before = gc.get_freeze_count()
settle_heap()
young = [[k] for k in range(5_000)]  # fewer allocations than the new threshold
print(json.dumps({"before": before, "frozen": gc.get_freeze_count(), "counts": gc.get_count(),
                  "threshold": gc.get_threshold(), "young": YOUNG_THRESHOLD}))
"""


def test_settle_heap_freezes_what_start_up_kept_and_collects_young_less_often() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         check=True, timeout=60)  # fmt: skip
    probe = json.loads(out.stdout)
    assert probe["before"] == 0
    assert probe["frozen"] >= 50_000  # the kept lists are out of the collector's scans
    assert probe["threshold"][0] == probe["young"] == 10_000
    # 5,000 new lists have not triggered a young collection (CPython's 700 would have)
    assert probe["counts"][0] >= 5_000
