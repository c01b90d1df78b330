"""The Gymnasium environment jostle/PegInHole-v0 (thesis ch. 1.1)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")


def test_import_jostle_does_not_import_gymnasium_or_register() -> None:
    code = ("import sys, jostle, jostle.continuous.peg; "
            "bad = [m for m in ('gymnasium', 'matplotlib', 'shapely', 'dask') "
            "if m in sys.modules]; "
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == ""


def test_registered_on_import_and_passes_the_env_checker() -> None:
    from gymnasium.utils.env_checker import check_env

    import jostle.gym

    assert jostle.gym.PEG_ENV_ID in gymnasium.registry
    env = gymnasium.make("jostle/PegInHole-v0")
    check_env(env.unwrapped)
    env.close()
    env2 = gymnasium.make("jostle.gym:jostle/PegInHole-v0")
    obs, _ = env2.reset(seed=0)
    assert env2.observation_space.contains(obs)


def test_seeded_episodes_are_identical() -> None:
    from jostle.gym import PegInHoleEnv

    def run(seed: int) -> list[np.ndarray]:
        env = PegInHoleEnv()
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(10):
            obs, _, term, trunc, _ = env.step(env.action_space.sample() * 0 + 0.05)
            out.append(obs)
            if term or trunc:
                break
        return out

    a, b = run(3), run(3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def _thesis_policy(env: object, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The thesis's loop as an agent: follow a useful reading, else a random motion."""
    from jostle.continuous.peg.model import random_motion

    p = env.params  # type: ignore[attr-defined]
    aligned = np.hypot(obs[1], obs[2]) <= p.align_tol and abs(obs[3]) <= np.radians(
        p.align_tol_deg)
    if obs[0] > 0.5 and not aligned:
        env.image_frame = True  # type: ignore[attr-defined]
        return env.action_for_motion(obs[1:4] * p.sensed_gain)  # type: ignore[attr-defined]
    env.image_frame = False  # type: ignore[attr-defined]
    return env.action_for_motion(random_motion(p, 1, rng=rng)[0])  # type: ignore[attr-defined]


def test_thesis_policy_inserts_from_the_fast_quadrant() -> None:
    from jostle.gym import PegInHoleEnv

    env = PegInHoleEnv()
    rng = np.random.default_rng(0)
    steps = []
    for ep in range(40):
        obs, info = env.reset(seed=ep, options={"start": (-5.0, -4.0, 0.01)})
        assert info["quadrant"] == 3
        t = 0
        while True:
            t += 1
            obs, r, term, trunc, info = env.step(_thesis_policy(env, obs, rng))
            assert r == -1.0
            if term or trunc:
                break
        assert term and info["inserted"] and obs[4] == 1.0
        steps.append(t)
    # two motions to insert (the recognising pass is the env's termination); the mean over 40
    # runs lies well below the slow quadrants' ~15
    assert np.median(steps) == 2
    assert np.mean(steps) < 5


def test_env_mean_matches_the_simulator() -> None:
    # the thesis policy in the env and the vectorised simulator are the same process (no false
    # slit): 150 env runs against 4000 simulated, |difference| <= 4.5 combined standard errors
    # (false-failure rate about 7e-6 under the normal approximation)
    from jostle.continuous.peg import PegParams, run_trials
    from jostle.gym import PegInHoleEnv

    p = PegParams(false_positive=0.0)
    env = PegInHoleEnv(p)
    rng = np.random.default_rng(1)
    env_motions = []
    for ep in range(150):
        obs, _ = env.reset(seed=1000 + ep)
        t = 0
        while True:
            t += 1
            obs, _, term, trunc, _ = env.step(_thesis_policy(env, obs, rng))
            if term or trunc:
                break
        assert term
        env_motions.append(t + 1)  # + the recognising pass
    sim = run_trials(p, n_episodes=4000, rng=2)
    assert (sim.outcome == 0).all()
    a = np.asarray(env_motions, dtype=float)
    b = sim.motions.astype(float)
    se = np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    assert abs(a.mean() - b.mean()) <= 4.5 * se
