"""Prometheus metrics of the controller's batching worker (the process's /metrics serves them)."""

from __future__ import annotations

from prometheus_client import Histogram

BATCH_SIZE = Histogram("dexgrasp_controller_batch_size", "Requests denoised together per policy call",
                       buckets=(1, 2, 3, 4, 6, 8, 12, 16, 24, 32))
STAGE_SECONDS = Histogram("dexgrasp_controller_stage_seconds", "Time per policy call and stage", ["stage"],
                          buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.15, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0))
