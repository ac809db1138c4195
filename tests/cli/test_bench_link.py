"""``towfleet bench link``: both transports' figures from one run, as JSON (in a process of
its own, as ``settle_heap`` must not freeze the test process's heap)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.timeout(240)


def _bench(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cli.main", "bench", "link", *args],
                          cwd=REPO, capture_output=True, text=True, timeout=200)  # fmt: skip


def test_bench_link_reports_the_websocket_hub_beside_the_mqtt_bridge() -> None:
    out = _bench("--transport", "both", "--robots", "4", "--seconds", "2",
                 "--vehicle-processes", "2", "--own-broker", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout)
    ws, mqtt = figures["websocket"], figures["mqtt"]
    assert ws["robots"] == 4 and ws["events_sent"] > 0
    assert ws["events_delivered"] == ws["events_sent"] and ws["events_duplicated"] == 0
    assert mqtt["robots"] == 4 and mqtt["vehicle_processes"] == 2
    assert mqtt["broker"] == "own mosquitto (set_tcp_nodelay true)"
    assert mqtt["states_per_s_sent"] == 4.0 and mqtt["visualizations_per_s_sent"] == 40.0
    # four idle robots at 1 and 10 Hz for 2 s: every robot's messages reach the bridge
    assert mqtt["visualizations_per_s"] >= 0.8 * 40.0
    assert mqtt["states_per_s"] >= 0.5 * 4.0
    for name in ("state", "visualization"):
        p50, p99 = mqtt[f"{name}_latency_p50_ms"], mqtt[f"{name}_latency_p99_ms"]
        assert 0 <= p50 <= p99, (name, p50, p99)
    # the processes' CPU time per message taken (read in 10 ms ticks: the broker's share of
    # 2 s of four robots may read 0): the Python sides used some, no side a whole core
    cpu = mqtt["cpu_us_per_message"]
    assert set(cpu) == {"bridge", "vehicles", "broker"}
    assert cpu["bridge"] + cpu["vehicles"] > 0, cpu
    for side, us in cpu.items():
        assert 0 <= us < 1e6 / (mqtt["states_per_s"] + mqtt["visualizations_per_s"]), (side, us)


def test_bench_link_refuses_more_vehicle_processes_than_robots() -> None:
    out = _bench("--transport", "mqtt", "--robots", "2", "--vehicle-processes", "3")
    assert out.returncode == 2
    assert "--vehicle-processes: 3 must be 1 to --robots" in out.stderr
