"""Prometheus metrics of the service: request counts and latency by route and status, plan stages."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Histogram, generate_latest

_LATENCY_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.02, 0.04, 0.08, 0.16, 0.32, 0.64, 1.28, 2.56, 5.12, 10.24)


class ServiceMetrics:
    """A registry of its own per app (so tests and several apps in one process do not clash)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "screwgrasp_requests_total",
            "HTTP requests by route, method and status",
            ["route", "method", "status"],
            registry=self.registry,
        )
        self.latency = Histogram(
            "screwgrasp_request_duration_seconds",
            "HTTP request latency by route and method",
            ["route", "method"],
            buckets=_LATENCY_BUCKETS,
            registry=self.registry,
        )
        self.stages = Histogram(
            "screwgrasp_plan_stage_seconds",
            "Planner stage durations",
            ["stage"],
            buckets=_LATENCY_BUCKETS,
            registry=self.registry,
        )

    def observe(self, route: str, method: str, status: int, seconds: float) -> None:
        """Count one request and record its latency."""
        self.requests.labels(route, method, str(status)).inc()
        self.latency.labels(route, method).observe(seconds)

    def observe_stages(self, timing_ms: dict[str, float]) -> None:
        """Record a plan's stage timings (milliseconds)."""
        for stage, ms in timing_ms.items():
            self.stages.labels(stage).observe(ms / 1e3)

    def exposition(self) -> bytes:
        """The Prometheus text format."""
        return generate_latest(self.registry)
