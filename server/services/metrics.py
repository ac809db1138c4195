"""Prometheus metrics of one dispatcher (its own registry, so tests can run several)."""

from __future__ import annotations

from collections.abc import Mapping

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest

_LATENCY_BUCKETS_S = (0.002, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5)


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        r = self.registry
        self.requests = Counter(
            "towfleet_http_requests", "HTTP requests", ["method", "handler", "status"], registry=r
        )
        self.latency = Histogram(
            "towfleet_http_request_duration_seconds",
            "HTTP request duration",
            ["handler"],
            buckets=_LATENCY_BUCKETS_S,
            registry=r,
        )
        self.rides_created = Counter(
            "towfleet_rides_created", "rides created", ["priority"], registry=r
        )
        self.rides_by_status = Gauge("towfleet_rides", "rides by status", ["status"], registry=r)
        self.robots_by_status = Gauge("towfleet_robots", "robots by status", ["status"], registry=r)
        self.agents_connected = Gauge(
            "towfleet_agents_connected", "agents with an open link", registry=r
        )
        self.event_subscribers = Gauge(
            "towfleet_event_subscribers", "open /api/v1/events streams", registry=r
        )
        self.assignment_seconds = Histogram(
            "towfleet_assignment_pass_seconds",
            "duration of one assignment pass",
            buckets=_LATENCY_BUCKETS_S,
            registry=r,
        )
        self.orders_sent = Counter("towfleet_orders_sent", "orders sent to agents", registry=r)

    def observe_request(self, method: str, handler: str, status: int, seconds: float) -> None:
        self.requests.labels(method, handler, str(status)).inc()
        self.latency.labels(handler).observe(seconds)

    def set_counts(self, gauge: Gauge, counts: Mapping[str, int], names: list[str]) -> None:
        for name in names:
            gauge.labels(name).set(counts.get(name, 0))

    def render(self) -> bytes:
        return generate_latest(self.registry)
