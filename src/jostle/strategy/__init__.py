"""Strategies: what the robot does given what it knows (thesis §2.3)."""

from jostle.strategy.tabular import (
    INFORMATION_KINDS,
    StationaryStrategy,
    strategy_from_table,
    uniform,
    weighted,
)

__all__ = ["INFORMATION_KINDS", "StationaryStrategy", "strategy_from_table", "uniform", "weighted"]
