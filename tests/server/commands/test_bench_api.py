"""``towfleet bench api --json`` on a tiny load: the JSON it promises (no timing asserted)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli.main import main

pytestmark = pytest.mark.slow  # a benchmark run, 65 requests through a dispatcher

WARD = Path(__file__).resolve().parents[1] / "maps" / "ward.yaml"


def test_bench_api_prints_one_json_object_with_the_promised_fields(
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = [
        "bench",
        "api",
        "--json",
        "--map",
        str(WARD),
        "--requests",
        "60",
        "--warmup",
        "5",
        "--concurrency",
        "4",
        "--rate",
        "100",
    ]
    assert main(args) == 0
    out = capsys.readouterr()
    result = json.loads(out.out)
    assert {
        "rides_per_s",
        "p50_ms",
        "p99_ms",
        "baseline_rps",
        "ratio_vs_baseline",
        "database",
    } <= set(result)
    assert result["database"] == "sqlite" and result["errors"] == 0
    assert result["requests"] == 60 and result["concurrency"] == 4
    assert 0 < result["p50_ms"] <= result["p99_ms"]
    assert result["ratio_vs_baseline"] == pytest.approx(
        result["rides_per_s"] / result["baseline_rps"],
        abs=2e-3,  # each is rounded
    )
    assert result["latency_rate_per_s"] == 100.0
    assert "bench api: dispatcher: capacity, 60 requests from 4 clients" in out.err
    assert "bench api: baseline: latency at 100 rides/s, 60 requests" in out.err


def test_bench_api_refuses_a_missing_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "api", "--map", str(tmp_path / "missing.yaml")]) == 2
    assert "no such map file" in capsys.readouterr().err
