"""The vectorised Monte-Carlo engine and its backends (design §1.8)."""

from __future__ import annotations

from jostle.mc.backends import BACKENDS, DaskBackend, SerialBackend, get_backend
from jostle.mc.engine import (
    DEFAULT_CHUNK_SIZE,
    ChunkResult,
    ChunkStore,
    GeometricParams,
    WorkUnit,
    geometric_init,
    geometric_step,
    run_chunk,
    simulate,
    sweep,
)
from jostle.mc.results import (
    Proportion,
    SimulationResult,
    SweepResult,
    binomial_se,
    wilson_interval,
)

__all__ = [
    "BACKENDS",
    "DEFAULT_CHUNK_SIZE",
    "ChunkResult",
    "ChunkStore",
    "DaskBackend",
    "GeometricParams",
    "Proportion",
    "SerialBackend",
    "SimulationResult",
    "SweepResult",
    "WorkUnit",
    "binomial_se",
    "geometric_init",
    "geometric_step",
    "get_backend",
    "run_chunk",
    "simulate",
    "sweep",
    "wilson_interval",
]
