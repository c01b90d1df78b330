"""``jostle/Navigate-v0``: passes Gymnasium's checker, seeded determinism, hostile actions rejected."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import jostle.gym  # noqa: E402, F401
from jostle.errors import ParameterError  # noqa: E402


def test_check_env() -> None:
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("jostle/Navigate-v0").unwrapped
    check_env(env, skip_render_check=True)


def test_seeded_runs_are_identical() -> None:
    def run(seed: int) -> list[float]:
        env = gymnasium.make("jostle/Navigate-v0", world="u-trap")
        obs, _ = env.reset(seed=seed)
        out = list(obs)
        act = np.random.default_rng(seed)
        for _ in range(50):
            obs, *_ = env.step(np.array([act.uniform(-1, 1)], dtype=np.float32))
            out += list(obs)
        return out

    assert run(3) == run(3) and run(3) != run(4)


def test_reaches_goal_from_next_to_it() -> None:
    env = gymnasium.make("jostle/Navigate-v0", world="u-trap", sigma_sense=0.0).unwrapped
    w = env.world
    r, c = np.argwhere(w.goal)[0]
    env.reset(seed=0, options={"start": (r + 1.5, c + 0.5)})
    _, reward, terminated, truncated, _ = env.step(np.array([-0.5], dtype=np.float32))
    assert terminated and not truncated and reward == -1.0


@pytest.mark.parametrize("bad", [np.array([np.nan]), "left"])
def test_bad_actions_raise(bad: object) -> None:
    env = gymnasium.make("jostle/Navigate-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ParameterError):
        env.step(bad)  # type: ignore[arg-type]


def test_bad_start_raises() -> None:
    env = gymnasium.make("jostle/Navigate-v0").unwrapped
    with pytest.raises(ParameterError, match="finite"):
        env.reset(seed=0, options={"start": [float("nan"), 0.0]})
