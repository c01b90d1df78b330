"""The peg-in-hole loop, its baselines, the experiment and the Markov estimate (thesis ch. 1.1)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from jostle.continuous.peg import (
    PegParams,
    compare,
    experiment,
    markov_chain_task,
    markov_estimate,
    peg_init,
    peg_step,
    run_trials,
    summarize,
    trajectories,
)
from jostle.continuous.peg.analysis import _solve_chain_linear
from jostle.continuous.peg.model import random_motion, spiral_offset
from jostle.errors import ParameterError

#: Everything exact: no calibration bias, no control error, no edge noise, no false slit.
EXACT = dict(edge_noise=0.0, blooming=0.0, calib_rot_deg=0.0, calib_scale=0.0, calib_offset=0.0,
             control_rel=0.0, control_abs=0.0, control_rot_rel=0.0, control_rot_abs_deg=0.0,
             false_positive=0.0)


def test_params_validation_names_the_value() -> None:
    with pytest.raises(ParameterError, match=re.escape("strategy='zigzag': expected one of")):
        PegParams(strategy="zigzag")
    with pytest.raises(ParameterError, match=re.escape("random_step=0.0: expected a number >")):
        PegParams(random_step=0.0)
    with pytest.raises(ParameterError, match=re.escape("false_positive=1.0")):
        PegParams(false_positive=1.0)
    with pytest.raises(ParameterError, match=re.escape("unknown PegParams field(s) ['nope']")):
        PegParams().replace(nope=1.0)
    with pytest.raises(ParameterError, match=re.escape("n_episodes=0")):
        run_trials(PegParams(), n_episodes=0)


def test_deterministic_loop_cycles_on_a_constructed_case_and_randomized_escapes() -> None:
    # peg just towards the camera from the hole (blind: the far gap hides behind the peg's top
    # edge, the near gap is closed); the fixed fallback (+x, 2.5 mm) moves it to where the far
    # gap is seen, and the camera's parallax-biased motion brings it back to the blind spot
    p = PegParams(strategy="deterministic", fallback_angle_deg=0.0, **EXACT)
    tr = trajectories(p, n_episodes=1, horizon=60, rng=0, start=np.array([[0.8, 0.3, 0.0]]))[0]
    assert tr.outcome == "censored"
    poses = tr.poses
    # exactly periodic after a transient: the pose 3 motions later is the same
    np.testing.assert_allclose(poses[-1], poses[-4], atol=1e-9)
    assert not np.allclose(poses[-1], poses[-2])
    assert tr.kinds[-3:].count("fallback") == 1
    # the randomized loop from the same start always gets out (200 of 200 within 300 motions)
    pr = p.replace(strategy="randomized")
    trs = trajectories(pr, n_episodes=200, horizon=300, rng=0,
                       start=np.tile([0.8, 0.3, 0.0], (200, 1)))
    assert all(t.outcome == "inserted" for t in trs)


def test_determinism_under_a_seed_and_independence_of_progress() -> None:
    p = PegParams()
    a = run_trials(p, n_episodes=600, rng=11, chunk_size=256)
    b = run_trials(p, n_episodes=600, rng=11, chunk_size=256, progress=False)
    c = run_trials(p, n_episodes=600, rng=12, chunk_size=256)
    np.testing.assert_array_equal(a.motions, b.motions)
    np.testing.assert_array_equal(a.final, b.final)
    np.testing.assert_array_equal(a.transitions, b.transitions)
    assert not np.array_equal(a.motions, c.motions)


def test_same_runs_as_the_mc_engine() -> None:
    engine = pytest.importorskip("jostle.mc.engine")
    p = PegParams(false_positive=0.0)
    mine = run_trials(p, n_episodes=500, horizon=100, rng=5, chunk_size=128)
    res = engine.simulate(peg_step, peg_init, p, n_episodes=500, horizon=100, rng=5,
                          chunk_size=128)
    np.testing.assert_array_equal(np.asarray(res.success), mine.outcome == 0)
    np.testing.assert_array_equal(np.asarray(res.steps)[mine.outcome == 0],
                                  mine.motions[mine.outcome == 0])


def _reference_run_trials(params: PegParams, n: int, horizon: int, rng: int, chunk: int
                          ) -> list[np.ndarray]:
    """The peg's own chunk runner before it moved onto the engine (kept as the reference)."""
    from jostle.continuous.peg import sim as ps

    seeds = np.random.SeedSequence(rng).spawn(math.ceil(n / chunk))
    parts = []
    for i, seed in enumerate(seeds):
        m = min(chunk, n - i * chunk)
        gen = np.random.default_rng(seed)
        state = tuple(np.asarray(a, dtype=np.float64) for a in peg_init(params, m, gen))
        final = [np.array(a, copy=True) for a in state]
        ids, live = np.arange(m), np.ones(m, dtype=bool)
        for _ in range(horizon):
            if not live.any():
                break
            state, done = peg_step(params, state, gen)
            ended = live & (state[ps._STATUS] != ps._RUNNING)
            for j in range(ps._N_STATE):
                final[j][ids[ended]] = state[j][ended]
            new = done & live
            if new.any():
                live &= ~new
                if live.sum() <= 0.75 * live.size:
                    keep = np.flatnonzero(live)
                    state = tuple(a[keep] for a in state)
                    ids, live = ids[keep], np.ones(keep.size, dtype=bool)
        for j in range(ps._N_STATE):
            final[j][ids[live]] = state[j][live]
        parts.append(final)
    return [np.concatenate([p[j] for p in parts]) for j in range(ps._N_STATE)]


@pytest.mark.parametrize("strategy", ["randomized", "deterministic"])
def test_engine_runs_are_the_old_chunk_runners_bit_for_bit(strategy: str) -> None:
    # moving the peg onto the engine kept its random stream: same seed, same chunking, same bytes
    from jostle.continuous.peg import sim as ps

    p = PegParams(strategy=strategy)
    ref = _reference_run_trials(p, 600, 150, 11, 256)
    t = run_trials(p, n_episodes=600, horizon=150, rng=11, chunk_size=256)
    np.testing.assert_array_equal(t.final, np.column_stack([ref[ps._X], ref[ps._Y], ref[ps._TH]]))
    np.testing.assert_array_equal(t.calibration, ref[ps._CAL])
    np.testing.assert_array_equal(t.transitions, ref[ps._TRANS].sum(axis=0).reshape(4, 5))
    inserted = ref[ps._STATUS] == ps._SUCCESS
    np.testing.assert_array_equal(t.motions[inserted], ref[ps._MOTIONS][inserted])
    assert t.inserted.sum() == inserted.sum() > 0


def test_peg_never_counts_an_insertion_it_did_not_make() -> None:
    tr = run_trials(PegParams(), n_episodes=800, rng=3)
    from jostle.continuous.peg.geometry import fits

    ok = tr.outcome == 0
    assert fits(tr.params.rect, tr.final[ok]).all()
    assert not fits(tr.params.rect, tr.final[tr.outcome == 2]).any()  # false slits: not in
    # sensed + other motions + the recognising pass = motions
    np.testing.assert_array_equal((tr.n_sensed + tr.n_other + 1)[ok], tr.motions[ok])


def test_random_motion_distribution_calibrated() -> None:
    # uniform in the disc of radius R: E|t| = 2R/3, Var|t| = R^2/2 - 4R^2/9 = R^2/18.
    # 10^5 draws: |mean - 2R/3| <= 4.5 SE fails falsely with probability ~7e-6
    p = PegParams()
    m = random_motion(p, 100_000, rng=np.random.default_rng(2))
    r = np.hypot(m[:, 0], m[:, 1])
    se = math.sqrt(p.random_step**2 / 18.0 / r.size)
    assert abs(r.mean() - 2.0 * p.random_step / 3.0) <= 4.5 * se
    assert r.max() <= p.random_step
    assert np.abs(m[:, 2]).max() <= math.radians(p.random_rot_deg)


def test_spiral_points_are_spaced_by_the_step() -> None:
    p = PegParams()
    pts = spiral_offset(p, np.arange(0, 800))
    gaps = np.hypot(*np.diff(pts, axis=0).T)
    assert gaps.max() <= p.spiral_step * 1.01  # chords never longer than the arc step
    r = np.hypot(pts[:, 0], pts[:, 1])
    assert r[-1] == pytest.approx(math.sqrt(799 * p.spiral_step * p.spiral_pitch / math.pi))


def test_spiral_search_finds_a_hole_it_can_fit() -> None:
    # an unrotated peg 3 mm off: the blind spiral reaches the hole in roughly the number of
    # points covering a 3 mm disc (pi 3^2 / 0.36 = 79), never faster than the straight line
    p = PegParams(strategy="spiral", **EXACT)
    trs = trajectories(p, n_episodes=1, horizon=500, rng=0, start=np.array([[-2.0, 2.2, 0.0]]))
    assert trs[0].outcome == "inserted"
    assert 20 < trs[0].motions < 200


def test_structure_fast_quadrant_opposite_the_camera() -> None:
    # 4000 runs, ~1000 per quadrant.  The fast quadrant's mean has SE ~0.05 and the others' ~0.4;
    # the margins below (fast < 5, others > 2.5x fast) are > 10 SE, false-failure rate < 1e-9
    e = experiment(PegParams(), n_episodes=4000, rng=20261213)
    assert e.fast_quadrant == "Q3"
    q = e.quadrants
    assert q["Q3"].mean_motions < 5.0
    assert q["Q3"].median_motions == 3.0  # two motions to insert, one to recognise (L793-795)
    for k in ("Q1", "Q2", "Q4"):
        assert q[k].mean_motions > 2.5 * q["Q3"].mean_motions
    assert e.to_dict()["camera"]["offset_quadrant"] == "Q1"
    # moving the camera to the other side moves the fast region with it (nothing is per quadrant)
    e2 = experiment(PegParams(camera_x=-60.0, camera_y=-40.0), n_episodes=2000, rng=1)
    assert e2.fast_quadrant == "Q1"


def test_markov_chain_from_the_transition_counts() -> None:
    tr = run_trials(PegParams(), n_episodes=1500, rng=4)
    task, prob = markov_chain_task(tr)
    assert task.state_names == ("Q1", "Q2", "Q3", "Q4", "IN") and task.action_names == ("move",)
    assert task.goal.tolist() == [False, False, False, False, True]
    started = np.bincount(tr.start_quadrant - 1, minlength=4) > 0
    assert task.start.tolist() == [*started.tolist(), False]
    np.testing.assert_allclose(prob.sum(axis=1), 1.0)
    np.testing.assert_allclose(prob, tr.transitions / tr.transitions.sum(axis=1, keepdims=True))
    # the task's rows are the observed frequencies: counts / total, correctly rounded
    m = task.model
    for i in range(4):
        lo, hi = int(m.row_ptr[i]), int(m.row_ptr[i + 1])
        row = tr.transitions[i]
        assert m.succ[lo:hi].tolist() == np.flatnonzero(row).tolist()
        assert m.prob[lo:hi].tolist() == [int(c) / int(row.sum()) for c in row[row > 0]]
    # any solver can be plugged in; here the direct linear solve (the CLI uses the foundation's)
    mk = markov_estimate(tr, lambda d: _solve_chain_linear(prob), solver_name="linear")
    np.testing.assert_allclose(mk.expected, _solve_chain_linear(prob) + 1.0)
    assert mk.solver == "linear"
    w = np.bincount(tr.start_quadrant - 1, minlength=4) / tr.n_trials
    assert mk.overall == pytest.approx(float(w @ mk.expected))
    # rough agreement with the simulation it was estimated from (the quadrant process is not
    # exactly Markov): within 25% overall
    e = summarize(tr)
    assert abs(mk.overall - e.overall_mean) <= 0.25 * e.overall_mean


def test_experiment_json_shape() -> None:
    d = experiment(PegParams(), n_episodes=300, rng=2,
                   markov_solver=lambda t: np.full(4, 2.0)).to_dict()
    assert d["markov_estimate"] == pytest.approx(3.0)  # 2 steps + the recognising pass
    for key in ("trials", "overall_mean_motions", "fast_quadrant", "quadrants",
                "markov_estimate", "never_inserted", "camera"):
        assert key in d
    assert d["trials"] == 300
    assert set(d["quadrants"]) == {"Q1", "Q2", "Q3", "Q4"}
    for v in d["quadrants"].values():
        lo, hi = v["ci95"]
        assert lo <= v["mean_motions"] <= hi
        assert set(v) >= {"mean_motions", "ci95", "trials"}
    assert sum(v["trials"] for v in d["quadrants"].values()) == 300


def test_compare_reports_cycles_of_the_deterministic_loop() -> None:
    c = compare(PegParams(), n_episodes=150, horizon=150, rng=9, fallback_angles_deg=(0.0,),
                spiral_horizon=400)
    d = c.to_dict()
    assert set(d) == {"randomized", "deterministic@0", "spiral"}
    assert d["randomized"]["censored"] == 0
    assert d["deterministic@0"]["censored"] > 0
    assert sum(d["deterministic@0"]["censored_final_quadrants"].values()) == \
        d["deterministic@0"]["censored"]


def test_same_numbers_in_a_process_with_another_hash_seed() -> None:
    from _procs import python_stdout

    code = ("from jostle.continuous.peg import PegParams, run_trials; "
            "t = run_trials(PegParams(), n_episodes=200, rng=7, chunk_size=64); "
            "print(t.motions.tolist(), t.final.round(12).tolist())")
    outs = [python_stdout(code, hash_seed=h) for h in ("1", "12345")]
    assert outs[0] == outs[1]
    t = run_trials(PegParams(), n_episodes=200, rng=7, chunk_size=64)
    assert outs[0].startswith(str(t.motions.tolist()))


def test_trajectories_reject_non_finite_starts() -> None:
    with pytest.raises(ParameterError, match="finite poses"):
        trajectories(PegParams(), n_episodes=1, start=np.array([[float("nan"), 0.0, 0.0]]))
    with pytest.raises(ParameterError, match="shape"):
        trajectories(PegParams(), n_episodes=2, start=np.array([[0.0, 0.0, 0.0]]))
