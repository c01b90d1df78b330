"""Backchaining strong preimages and SELECT guessing (thesis §4.1-4.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from jostle.continuous.preimage import Scene, VelocityCone, simulate_motion, strong_preimage
from jostle.continuous.preimage.backchain import (
    backchain,
    demo_scene,
    select_probabilities,
    simulate_guessing_loop,
)
from jostle.errors import ParameterError

DIRS4 = [0.0, 90.0, 180.0, 270.0]


@pytest.fixture(scope="module")
def tree() -> list:
    return backchain(demo_scene(), (4.7, 1.5, 5.3, 2.0), directions_deg=DIRS4).nodes


def test_select_lp_on_a_known_cover() -> None:
    # Three intervals covering [0, 3]: [0,2], [1,3], [0,1].  Cells (0,1), (1,2), (2,3) are covered
    # by {0,2}, {0,1}, {1}: the best worst-case mix puts 1/2 on each of the first two: t* = 1/2.
    S = shapely.box(0, 0, 3, 1)
    P = [shapely.box(0, 0, 2, 1), shapely.box(1, 0, 3, 1), shapely.box(0, 0, 1, 1)]
    r = select_probabilities(S, P)
    assert r.value == pytest.approx(0.5)
    assert r.expected_trials == pytest.approx(2.0)
    # disjoint pieces each needed: t* = 1/m (thesis-notes §4.2.1)
    Q = [shapely.box(k, 0, k + 1, 1) for k in range(3)]
    assert select_probabilities(S, Q).value == pytest.approx(1 / 3)
    # an uncovered part: no convergent guessing
    u = select_probabilities(S, Q[:2])
    assert u.value == 0.0 and math.isinf(u.expected_trials)
    assert u.uncovered_area == pytest.approx(1.0)


def test_one_and_two_step_chains(tree: list) -> None:
    r1 = backchain(demo_scene(), (4.7, 1.5, 5.3, 2.0), directions_deg=DIRS4, tree=tree)
    assert r1.chain is not None and r1.chain.directions == (270.0,)
    r2 = backchain(demo_scene(), (1.0, 2.0, 2.0, 2.8), directions_deg=DIRS4, tree=tree)
    assert r2.chain is not None and r2.chain.directions == (0.0, 270.0)
    assert r2.to_dict()["chain_deg"] == [0.0, 270.0]


def test_select_when_no_chain_covers(tree: list) -> None:
    r = backchain(demo_scene(), (0.5, 4.0, 9.5, 5.0), directions_deg=DIRS4, tree=tree)
    assert r.chain is None and r.select is not None
    assert r.select.value == pytest.approx(1 / 3)
    assert r.select.q.sum() == pytest.approx(1.0)
    # Geometric trials with success 1/3 from the worst start: mean 3, sd sqrt(6) = 2.45; 3000
    # loops: se 0.0447; 4.5 se fails falsely about 7e-6 of the time.
    loop = simulate_guessing_loop(r, n_episodes=3000, rng=9)
    assert abs(loop.mean_trials - 3.0) <= 4.5 * math.sqrt(6 / 3000)
    assert loop.censored == 0 and loop.ci95[0] < loop.mean_trials < loop.ci95[1]
    # Uniform starts: success chance per trial p_u = sum_i q_i |P_i ∩ S| / |S| (exact areas),
    # geometric trials with mean 1/p_u and sd sqrt(1 - p_u)/p_u; same 4.5 se band.
    p_u = sum(qi * r.nodes[i].region.intersection(r.start).area / r.start.area
              for qi, i in zip(r.select.q, r.candidates, strict=True))
    assert 1 / 3 <= p_u < 0.35  # the SELECT value bounds every start's chance from below
    uni = simulate_guessing_loop(r, n_episodes=3000, rng=9, start="uniform")
    assert abs(uni.mean_trials - 1 / p_u) <= 4.5 * math.sqrt(1 - p_u) / p_u / math.sqrt(3000)


def test_chain_regions_are_sound_by_simulation(tree: list) -> None:
    # From sampled starts of the (0 -> 270) chain's region, the first motion under sampled
    # velocities of its cone always enters the next (shrunk) subgoal: simulate it with that
    # subgoal as the goal.
    node = next(n for n in tree if n.directions == (0.0, 270.0))
    sub = next(n for n in tree if n.directions == (270.0,)).region.buffer(-0.05)
    sc0 = demo_scene()
    ring = np.asarray(sub.exterior.coords)
    sc = Scene(world=sc0.world, obstacles=sc0.obstacles, goal=ring, friction=sc0.friction)
    rng = np.random.default_rng(3)
    x0, y0, x1, y1 = node.region.bounds
    pts = np.stack([rng.uniform(x0, x1, 4000), rng.uniform(y0, y1, 4000)], axis=1)
    inner = node.region.buffer(-1e-6)
    pts = pts[shapely.contains_xy(inner, pts[:, 0], pts[:, 1])][:400]
    cone = VelocityCone.from_degrees(0.0, 5.0)
    for k, v in enumerate((*cone.edges, cone.commanded)):
        res = simulate_motion(sc, pts, v)
        assert res.success.all(), k
    res = simulate_motion(sc, pts, cone.sample(len(pts), rng=5))
    assert res.success.all()


@settings(max_examples=15, deadline=None)
@given(st.floats(0.5, 4.4), st.floats(1.2, 5.8), st.integers(0, 2**31))
def test_blocked_shadow_is_sound(x: float, y: float, seed: int) -> None:
    """Property: with a free-space subgoal in the way, starts kept in the preimage succeed."""
    sc0 = demo_scene()
    sub = shapely.box(4.6, 0.6, 5.4, 5.0)
    sc = Scene(world=sc0.world, obstacles=sc0.obstacles,
               goal=np.asarray(sub.exterior.coords), friction=sc0.friction)
    cone = VelocityCone.from_degrees(0.0, 8.0)
    sp = strong_preimage(sc, cone)
    if not sp.region.buffer(-1e-6).contains(shapely.Point(x, y)):
        return
    v = np.vstack([cone.edges, cone.sample(64, rng=seed)])
    res = simulate_motion(sc, np.repeat([[x, y]], len(v), axis=0), v)
    assert res.success.all()


def test_shielding_by_the_goal_enlarges_the_preimage() -> None:
    # Moving right towards a tall subgoal in free space: starts left of it are safe although the
    # right wall (sticky) lies beyond it; an unshielded computation would lose them all.
    sc0 = demo_scene()
    sub = shapely.box(4.6, 0.6, 5.4, 5.0)
    sc = Scene(world=sc0.world, obstacles=sc0.obstacles,
               goal=np.asarray(sub.exterior.coords), friction=sc0.friction)
    sp = strong_preimage(sc, VelocityCone.from_degrees(0.0, 5.0))
    assert sp.contains([[2.5, 2.5], [3.0, 4.0]]).all()
    assert not sp.contains([[7.0, 2.5]]).any()


def test_bad_inputs() -> None:
    with pytest.raises(ParameterError, match="positive area"):
        backchain(demo_scene(), (1, 1, 1, 2), directions_deg=DIRS4)
    with pytest.raises(ParameterError, match="depth=0"):
        backchain(demo_scene(), (1, 2, 2, 3), depth=0)
    r = backchain(demo_scene(), (4.7, 1.5, 5.3, 2.0), directions_deg=[270.0], depth=1)
    with pytest.raises(ParameterError, match="no SELECT strategy"):
        simulate_guessing_loop(r)


@pytest.mark.parametrize("start,match", [((float("nan"), 0, 1, 1), "finite"),
                                         ((float("inf"), 0, 1, 1), "finite"),
                                         ((2, 0, 1, 1), "xmin < xmax"),
                                         ([[0, 0], [1, 1]], "three")])
def test_backchain_rejects_bad_start_regions(start: object, match: str) -> None:
    pytest.importorskip("shapely")
    from jostle.continuous.preimage.backchain import _polygon_of
    from jostle.errors import ParameterError

    with pytest.raises(ParameterError, match=match):
        _polygon_of(start)
