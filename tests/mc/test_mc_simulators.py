"""Every simulator runs on the engine: serial and Dask (1 and 2 workers) give identical bytes.

The simulators: discrete chains of induced models (:mod:`jostle.sim`), the planar loop, the
peg-in-hole, one-shot preimage motions, and the sieves.  Each is run with several chunks so that
the chunks really travel to different workers.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from jostle.mc.backends import DaskBackend, SerialBackend

pytest.importorskip("distributed")


def _digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _chain(backend: Any) -> str:
    from jostle.induced import induce
    from jostle.sim import simulate
    from jostle.strategy import uniform
    from jostle.tasks import grid

    g = grid(4)
    res = simulate(induce(g, uniform(g)), n_episodes=900, horizon=400, rng=77, chunk_size=256,
                   backend=backend)
    assert res.n_chunks == 4
    return _digest(res.steps, res.success)


def _plane(backend: Any) -> str:
    from jostle.continuous.plane import FeedbackLoop, PlaneEpisodes, feedback_init, feedback_step
    from jostle.mc.engine import simulate

    res = simulate(feedback_step, feedback_init, PlaneEpisodes(FeedbackLoop(goal_radius=2.0), 6.0),
                   n_episodes=700, horizon=5000, rng=3, chunk_size=256, backend=backend,
                   keep_final=True)
    assert res.final is not None
    return _digest(res.steps, res.success, *res.final)


def _peg(backend: Any) -> str:
    from jostle.continuous.peg import PegParams, run_trials

    t = run_trials(PegParams(), n_episodes=300, horizon=150, rng=9, chunk_size=128,
                   backend=backend)
    return _digest(t.motions, t.outcome, t.start, t.final, t.calibration, t.n_sensed, t.n_other,
                   t.transitions)


def _motion(backend: Any) -> str:
    from jostle.continuous.preimage import MotionParams, VelocityCone, run_motions
    from jostle.continuous.preimage.sieve import flat_sieve_scene

    scene = flat_sieve_scene(hole=1.0, period=2.0, height=2.0)
    params = MotionParams(scene, VelocityCone.from_degrees(-90, 30), region=(0.0, 0.0, 2.0, 2.0))
    res = run_motions(params, n_episodes=600, rng=5, chunk_size=200, backend=backend,
                      keep_final=True)
    assert res.final is not None
    return _digest(res.steps, res.success, *res.final)


def _sieves(backend: Any) -> str:
    from jostle.continuous.preimage import VelocityCone
    from jostle.continuous.preimage.sieve import (
        analyse_nonuniform_sieve,
        analyse_sieve,
        flat_sieve_scene,
    )

    scene = flat_sieve_scene(hole=1.0, period=2.0, height=2.0)
    a = analyse_sieve(scene, VelocityCone.from_degrees(-90, 20), window=(0.0, 2.0), height=2.0,
                      trials=500, rng=4, chunk_size=200, backend=backend).monte_carlo
    b = analyse_nonuniform_sieve(hole=1.0, period=2.0, eps=0.2, n_each=2, trials=300, rng=4,
                                 chunk_size=128, backend=backend).monte_carlo
    assert a is not None
    return repr((a.successes, sorted((k, v.successes) for k, v in b.items())))


@functools.cache
def _select_loop() -> Any:
    # a wide start band no single chain covers: SELECT over three chains, t* = 1/3
    from jostle.continuous.preimage.backchain import backchain, demo_scene

    res = backchain(demo_scene(), (0.5, 4.0, 9.5, 5.0), directions_deg=[0.0, 90.0, 180.0, 270.0])
    assert res.select is not None
    return res


def _guessing_params(start: str) -> Any:
    from jostle.continuous.preimage.backchain import GuessingParams

    res = _select_loop()
    assert res.select is not None
    return GuessingParams(res.select.q, tuple(res.nodes[i].region for i in res.candidates),
                          res.start, res.select.worst_point if start == "worst" else None)


def _guessing(backend: Any) -> str:
    from jostle.continuous.preimage.backchain import guessing_init, guessing_step
    from jostle.mc.engine import simulate

    # uniform starts: the rejection sampler draws a data-dependent number of uniforms per chunk
    res = simulate(guessing_step, guessing_init, _guessing_params("uniform"), n_episodes=700,
                   horizon=200, rng=12, chunk_size=256, backend=backend)
    assert res.n_chunks == 3
    return _digest(res.steps, res.success)


SIMULATORS: dict[str, Callable[[Any], str]] = {
    "chain": _chain, "plane": _plane, "peg": _peg, "motion": _motion, "sieves": _sieves,
    "guessing": _guessing,
}


@pytest.fixture(scope="module")
def serial() -> dict[str, str]:
    return {name: f(SerialBackend()) for name, f in SIMULATORS.items()}


@pytest.mark.parametrize("workers", [1, 2])
def test_every_simulator_identical_on_dask(serial: dict[str, str], workers: int) -> None:
    # threads (processes=False) start fast; the processes path is tested in test_mc_backends
    be = DaskBackend(n_workers=workers, processes=False)
    got = {name: f(be) for name, f in SIMULATORS.items()}
    assert got == serial


def test_serial_digests_depend_on_the_seed(serial: dict[str, str]) -> None:
    # the comparison above cannot pass vacuously: the digests are of real, seed-dependent data
    from jostle.continuous.peg import PegParams, run_trials

    t = run_trials(PegParams(), n_episodes=300, horizon=150, rng=10, chunk_size=128)
    assert _digest(t.motions, t.outcome, t.start, t.final, t.calibration, t.n_sensed,
                   t.n_other, t.transitions) != serial["peg"]
    assert len(set(serial.values())) == len(serial)


def test_peg_final_states_are_the_engines() -> None:
    # run_trials is the engine with keep_final: its records are the engine's final states
    from jostle.continuous.peg import PegParams, peg_init, peg_step, run_trials
    from jostle.mc.engine import simulate

    p = PegParams()
    t = run_trials(p, n_episodes=400, horizon=80, rng=21, chunk_size=128)
    res = simulate(peg_step, peg_init, p, n_episodes=400, horizon=80, rng=21, chunk_size=128,
                   keep_final=True)
    assert res.final is not None
    np.testing.assert_array_equal(t.final, np.column_stack(res.final[:3]))
    np.testing.assert_array_equal(t.outcome == 0, res.success)
    # the engine's steps are the peg's motions for inserted runs; censored and false ones sit
    # at the horizon in the engine and are told apart by the recorded status
    np.testing.assert_array_equal(res.steps[t.outcome == 0], t.motions[t.outcome == 0])
    assert math.isclose(res.success_rate, float(np.mean(t.outcome == 0)))


def test_guessing_loop_is_the_engine() -> None:
    # simulate_guessing_loop is the engine over guessing_step/init: same mean and interval bits
    from jostle.continuous.preimage.backchain import (
        guessing_init,
        guessing_step,
        simulate_guessing_loop,
    )
    from jostle.mc.engine import simulate

    for start in ("worst", "uniform"):
        loop = simulate_guessing_loop(_select_loop(), n_episodes=600, start=start, rng=31,
                                      chunk_size=256)
        res = simulate(guessing_step, guessing_init, _guessing_params(start), n_episodes=600,
                       horizon=10000, rng=31, chunk_size=256)
        assert (loop.mean_trials, loop.ci95, loop.censored) == (res.mean, res.ci95,
                                                                res.n_censored)
        assert loop.entropy == 31


def test_guessing_params_survive_pickling() -> None:
    # Dask with processes pickles the parameter point: the shapely regions must come back equal
    import pickle

    p = _guessing_params("worst")
    q = pickle.loads(pickle.dumps(p))
    assert np.array_equal(q.q, p.q) and np.array_equal(q.worst_point, p.worst_point)
    assert all(a.equals(b) for a, b in zip(q.regions, p.regions, strict=True))
    assert q.start_region.equals(p.start_region)
