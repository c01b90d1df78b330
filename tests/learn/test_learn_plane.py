"""The planar loop learned in rings (issue 17, part 3): identities, determinism, coverage."""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import binom

from jostle.continuous.plane import FeedbackLoop
from jostle.errors import ModelValidationError, ParameterError
from jostle.learn.confidence import LearnedTask, learn_task
from jostle.learn.logs import TransitionCounts
from jostle.learn.plane import (
    DEFAULT_EDGES,
    RingParams,
    _ring_of,
    ring_coverage,
    ring_discretiser,
    ring_learning_study,
    ring_runs,
    simulate_learned_chain,
)
from jostle.model.ambiguity import IntervalSet
from jostle.report.framework import KINDS, ReportContext

LOOP = FeedbackLoop(goal_radius=3.0)


def _chain_time(counts: TransitionCounts, goal: str) -> float:
    """Expected steps of the empirical chain by a dense solve of (I - Q) t = 1 (independent of
    jostle's analyses), start-weighted."""
    n = counts.n_states
    m = np.zeros((n, n))
    np.add.at(m, (counts.state, counts.next_state), counts.count)
    g = counts.states.index(goal)
    tr = [i for i in range(n) if i != g]
    p = m[np.ix_(tr, tr)] / m[tr].sum(axis=1, keepdims=True)
    t = np.linalg.solve(np.eye(len(tr)) - p, np.ones(len(tr)))
    w = counts.start_count[tr] / counts.start_count.sum()
    return float(w @ t)


def _extremal(lt: LearnedTask, row: int, v: np.ndarray, worst: bool) -> tuple[np.ndarray, np.ndarray]:
    """The adversary's distribution in one confidence set, by hand: successors ranked by value,
    mass pushed to the worst (or best) ones within the set."""
    amb = lt.ambiguity
    a, b = int(amb.row_ptr[row]), int(amb.row_ptr[row + 1])
    succ = np.asarray(amb.succ[a:b])
    order = np.argsort(-v[succ] if worst else v[succ], kind="stable")
    if isinstance(amb, IntervalSet):
        lo, hi = np.asarray(amb.lower[a:b]), np.asarray(amb.upper[a:b])
        p, rest = lo.copy(), 1.0 - lo.sum()
        for i in order:
            add = min(hi[i] - lo[i], rest)
            p[i] += add
            rest -= add
        return succ, p
    p = np.asarray(amb.center_prob[a:b]).copy()
    move = min(float(amb.radius[row]) / 2, 1.0 - p[order[0]])
    p[order[0]] += move
    for i in order[::-1]:  # take it from the other end of the ranking
        if i == order[0] or move <= 0:
            continue
        take = min(p[i], move)
        p[i] -= take
        move -= take
    return succ, p


def _reference_band(lt: LearnedTask, worst: bool) -> float:
    """Worst (or best) expected steps over the sets by policy iteration with dense solves, written
    apart from jostle's interval analyses; inf when the adversary can avoid the goal."""
    m, n = lt.task.model, lt.task.n_states
    goal = np.asarray(lt.task.goal)
    tr = np.flatnonzero(~goal)
    rows = {int(m.pair_state[q]): int(m.pair_ptr[q]) for q in range(m.n_pairs)
            if int(m.pair_action[q]) >= 0}
    v = np.zeros(n)
    for _ in range(100):
        p = np.zeros((n, n))
        for st, row in rows.items():
            succ, dist = _extremal(lt, row, v, worst)
            p[st, succ] += dist
        reach = goal.copy()  # states reaching the goal on the adversary's chain (p > 0 edges)
        for _ in range(n):
            reach = reach | ((p > 0) & reach[None, :]).any(axis=1)
        if not reach.all():
            return math.inf
        q = np.eye(len(tr)) - p[np.ix_(tr, tr)]
        new = np.zeros(n)
        new[tr] = np.linalg.solve(q, np.ones(len(tr)))
        if (new < 0).any() or not np.isfinite(new).all():
            return math.inf
        if np.allclose(new, v, rtol=1e-13, atol=0):
            break
        v = new
    return float(lt.start_weights @ v)


def test_band_matches_an_independent_solver() -> None:
    """The band's ends equal policy iteration over the confidence sets written by hand."""
    finite = 0
    for n_runs, bound in itertools.product((50, 2000), ("clopper-pearson", "weissman")):
        counts = ring_runs(LOOP, 10.0, n_episodes=n_runs, rng=31).counts
        lt = learn_task(counts, ["r0"], bound=bound)
        band = lt.expected_steps()
        lo, hi = _reference_band(lt, worst=False), _reference_band(lt, worst=True)
        assert band.lower == pytest.approx(lo, rel=1e-6)
        if math.isinf(hi):
            assert math.isinf(band.upper)
        else:
            assert band.upper == pytest.approx(hi, rel=1e-6)
            finite += 1
        assert lo < band.point < hi
    assert finite == 3  # Weissman's worst case of 50 runs is unbounded; the others are finite


def test_rings_use_the_discretiser_bins() -> None:
    """The ring the step function counts is the bin of the Discretiser's labels, edges included."""
    disc = ring_discretiser(LOOP, DEFAULT_EDGES)
    from jostle.continuous.plane import PlaneEpisodes

    params = RingParams(PlaneEpisodes(LOOP, 10.0), tuple(disc.bins["r"]))
    r = np.concatenate([np.array(disc.bins["r"]), np.random.default_rng(0).uniform(0, 15, 500)])
    ring = _ring_of(params, (r.copy(), np.zeros_like(r)))
    labels = disc.labels({"r": r})
    assert labels.tolist() == [f"r{i}" for i in ring]
    assert labels[0] == "r1"  # the goal radius itself is outside the goal disk's interior bin


def test_counts_add_up_and_point_is_the_runs_mean() -> None:
    """Steps logged = steps run; the empirical chain's time (dense solve) = the runs' mean."""
    runs = ring_runs(LOOP, 10.0, n_episodes=400, rng=7)
    c = runs.counts
    assert runs.result.n_censored == 0
    assert c.n_steps == int(runs.result.steps.sum()) == int(c.count.sum())
    assert c.start_count.sum() == 400 and c.states[0] == "r0"
    # every run ends with one step into the goal
    assert c.count[c.next_state == 0].sum() == 400
    dense = _chain_time(c, "r0")
    assert dense == pytest.approx(runs.mean, rel=1e-9)
    for bound in ("weissman", "clopper-pearson"):
        band = learn_task(c, ["r0"], bound=bound).expected_steps()
        assert band.point == pytest.approx(dense, rel=1e-7)
        assert band.lower < band.point < band.upper


def test_censoring_breaks_the_identity_and_is_reported() -> None:
    runs = ring_runs(LOOP, 10.0, n_episodes=200, horizon=150, rng=7)
    assert runs.result.n_censored > 0
    band = learn_task(runs.counts, ["r0"], bound="clopper-pearson").expected_steps()
    assert band.point > runs.mean  # the censored mean is a lower bound; the chain extrapolates


def test_determinism_by_seed() -> None:
    a = ring_learning_study((40, 80), reference_runs=60, rng=3).to_dict()
    b = ring_learning_study((40, 80), reference_runs=60, rng=np.random.SeedSequence(3)).to_dict()
    c = ring_learning_study((40, 80), reference_runs=60, rng=4).to_dict()
    assert a == b
    assert a["bands"] != c["bands"]


def test_band_shrinks_with_n() -> None:
    st = ring_learning_study((100, 1000, 10_000), reference_runs=2000, rng=11)
    for bound in ("weissman", "clopper-pearson"):
        w = [b.width for b in st.bands[bound]]
        assert np.isfinite(w[-1])
        assert all(x > y for x, y in itertools.pairwise(w)), (bound, w)
    cp = [b.width for b in st.bands["clopper-pearson"]]
    # radii ~ 1/sqrt(steps): a tenfold N narrows the band by about sqrt(10)
    assert 0.5 * np.sqrt(10) < cp[1] / cp[2] < 2 * np.sqrt(10)


def test_markov_ring_chain_is_covered() -> None:
    """On the learned point chain simulated itself, each 95% band holds with prob >= 0.95."""
    src = learn_task(ring_runs(LOOP, 10.0, n_episodes=300, rng=21).counts, ["r0"])
    truth = _chain_time(src.counts, "r0")
    assert src.expected_steps().point == pytest.approx(truth, rel=1e-7)
    reps = 20
    cov = ring_coverage(200, reps, source="chain", learned=src, rng=5)
    assert cov.truth == pytest.approx(truth, rel=1e-7)
    # the 1% quantile of Binomial(20, 0.95): with coverage exactly 0.95 (the least the bound
    # allows) fewer than 16 covered happens with probability binom.cdf(15, 20, 0.95) = 0.0026
    need = int(binom.ppf(0.01, reps, 0.95))
    assert need == 16 and binom.cdf(need - 1, reps, 0.95) < 0.003
    for bound in ("weissman", "clopper-pearson"):
        assert cov.covered[bound] >= need, (bound, cov.covered)
    # the chain's own runs start where the source's did and use its states
    c = simulate_learned_chain(src, n_episodes=50, rng=1)
    assert set(c.states) <= set(src.counts.states)
    assert c.start_count[c.states.index("r7")] == 50


def test_loop_coverage_is_measured() -> None:
    cov = ring_coverage(200, 3, source="loop", truth=165.0, rng=2)
    assert cov.repetitions == 3 and cov.source == "loop"
    assert 0 <= cov.covered["weissman"] <= 3
    assert np.isfinite(cov.runs_ci_width) and cov.runs_ci_width > 0
    d = cov.to_dict()
    assert set(d["rate"]) == {"weissman", "clopper-pearson"}


def test_errors() -> None:
    with pytest.raises(ModelValidationError, match=re.escape("ring edge 2.0 is not beyond the goal "
                                                             "radius 3.0")):
        ring_discretiser(LOOP, [2.0, 5.0])
    with pytest.raises(ModelValidationError, match="must increase"):
        ring_discretiser(LOOP, [5.0, 4.0])
    with pytest.raises(ParameterError, match=re.escape("truth=None")):
        ring_coverage(10, 1, source="loop")
    with pytest.raises(ParameterError, match=re.escape("source='x'")):
        ring_coverage(10, 1, source="x")
    with pytest.raises(ParameterError, match=re.escape("ns=()")):
        ring_learning_study(())


def test_section_checks_pass_in_quick_mode(tmp_path: Path) -> None:
    from jostle.report.sections import learning

    secs = learning._rings(ReportContext(out_dir=tmp_path, quick=True))
    assert [s.id for s in secs] == ["learning/plane-rings"]
    s = secs[0]
    assert s.error is None
    assert s.checks and all(c.passed for c in s.checks), [c.name for c in s.checks if not c.passed]
    assert all(c.kind == "prediction" for c in s.checks) and all(c.kind in KINDS for c in s.checks)
    assert any("equal the runs' mean" in c.name for c in s.checks)
    assert any("Markov chain" in c.name for c in s.checks)
    for f in s.figures:
        assert (tmp_path / f).stat().st_size > 1000
    ours = s.to_dict()["ours"]
    assert ours["thesis_size"]["n_runs"] == 50
    assert set(ours["covers_reference"]) == {"weissman", "clopper-pearson"}
    assert "coverage" in ours and ours["coverage"]["loop"]["source"] == "loop"


def test_log_through_jostle_learn(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A written log, learned by ``jostle learn --discretise``, gives the ring chain: its point
    estimate is the log's own mean steps, and the command's band is learn_task's."""
    import json

    from jostle.cli import main
    from jostle.learn.logs import count_transitions
    from jostle.learn.plane import write_ring_log

    log = tmp_path / "rings.csv"
    rows = write_ring_log(log, LOOP, 10.0, n_episodes=60, rng=4)
    disc = ring_discretiser(LOOP, DEFAULT_EDGES)
    counts = count_transitions(log, discretiser=disc)
    assert counts.n_steps == rows and counts.n_episodes == 60
    assert counts.start_count[counts.states.index("r7")] == 60
    assert _chain_time(counts, "r0") == pytest.approx(rows / 60, rel=1e-9)
    band = learn_task(counts, ["r0"], bound="clopper-pearson").expected_steps()
    spec = "r=" + ",".join(f"{e:g}" for e in disc.bins["r"])
    assert main(["learn", str(log), "--goal", "r0", "--discretise", spec, "--bound",
                 "clopper-pearson", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["expected_steps"]["point"] == pytest.approx(rows / 60, rel=1e-9)
    assert out["expected_steps"]["lower"] == pytest.approx(band.lower, rel=1e-9)
    assert out["expected_steps"]["upper"] == pytest.approx(band.upper, rel=1e-9)


def test_counts_identical_in_another_process() -> None:
    """Seeded ring counts do not depend on the process (hash seed) they are computed in."""
    import os
    import subprocess
    import sys

    code = ("from jostle.learn.plane import ring_runs; from jostle.continuous.plane import "
            "FeedbackLoop; c = ring_runs(FeedbackLoop(goal_radius=3.0), 10.0, n_episodes=40, "
            "rng=5).counts; print(c.states, c.count.tolist(), c.n_steps)")
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.strip()
    c = ring_runs(LOOP, 10.0, n_episodes=40, rng=5).counts
    assert out == f"{c.states} {c.count.tolist()} {c.n_steps}"
