"""The jamming diagram and wedging condition against the independent contact-force LP.

Golden values: Whitney (1982) gives the wedging condition ``depth < mu d``; the diagram's corners
``(1/mu, 1)`` and ``(-1/mu, -1 - 2 lambda)`` are our derivation (docs/loops.md).  The LP below
decides jamming from the definition (wall forces in their friction cones balancing the load), so
it checks the closed form rather than restating it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from jostle.continuous.loops import Slot, contact_tilt
from jostle.continuous.loops.jamming import held_by_contacts, wedges_by_contacts
from jostle.errors import ParameterError


def _held(slot: Slot, u: float, v: float) -> bool:
    return held_by_contacts(slot, u, v)


def _internal_force_possible(slot: Slot) -> bool:
    return wedges_by_contacts(slot)


@pytest.mark.parametrize("mu,depth", [(0.3, 0.6), (0.2, 0.9), (0.5, 1.4), (0.1, 0.25)])
def test_closed_form_matches_contact_lp(mu: float, depth: float) -> None:
    slot = Slot(width=1.0, clearance=0.01, mu=mu, depth=depth)
    assert not slot.wedged
    rng = np.random.default_rng(7)
    u = rng.uniform(-3 / mu, 3 / mu, 300)
    v = rng.uniform(-3 - 4 * slot.lam, 3 + 4 * slot.lam, 300)
    closed = slot.jammed(u, v)
    # points within 1e-7 of the boundary are left out: the LP's feasibility tolerance decides them
    far = np.abs(v - slot.boundary(u)) > 1e-7
    lp = np.array([_held(slot, a, b) for a, b in zip(u[far], v[far])])
    np.testing.assert_array_equal(closed[far], lp)
    assert 0 < lp.sum() < lp.size  # both sides of the boundary were tested


@pytest.mark.parametrize("mu,depth", [(0.3, 0.6), (0.25, 1.0)])
def test_corners_are_on_the_lp_boundary(mu: float, depth: float) -> None:
    slot = Slot(width=1.0, clearance=0.01, mu=mu, depth=depth)
    (ua, va), (ub, vb) = slot.corners
    assert (ua, va) == pytest.approx((1 / mu, 1.0))
    assert (ub, vb) == pytest.approx((-1 / mu, -1 - 2 * depth / (mu * 1.0)))
    for cu, cv in slot.corners:
        assert _held(slot, cu, cv - 1e-6) and not _held(slot, cu, cv + 1e-6)


@pytest.mark.parametrize("mu", [0.1, 0.3, 0.6])
def test_wedging_depth_is_mu_d(mu: float) -> None:
    width = 2.0
    slot = Slot(width=width, clearance=0.02, mu=mu, depth=1.0)
    assert slot.wedging_depth == pytest.approx(mu * width)
    for depth, wedged in [(0.9 * mu * width, True), (1.1 * mu * width, False)]:
        s = Slot(width=width, clearance=0.02, mu=mu, depth=depth)
        assert s.wedged is wedged
        assert _internal_force_possible(s) is wedged
        assert bool(s.jammed(0.0, 1e6)) is wedged  # wedged: even a huge moment is held


def test_sliding_band_and_mirror() -> None:
    slot = Slot(width=1.0, clearance=0.01, mu=0.3, depth=0.6)
    assert bool(slot.slides(0.0, 0.0))  # a straight push slides when not wedged
    lo, hi = slot.free_interval(0.0)
    assert (lo, hi) == pytest.approx((-slot.lam, slot.lam))
    assert bool(slot.jammed_mirror(0.0, slot.lam + 1e-9)) and not bool(slot.jammed(0.0, 0.0))


def test_contact_tilt_solves_the_geometry() -> None:
    th = contact_tilt(1.0, 0.01, 0.5)
    assert 1.0 * math.cos(th) + 0.5 * math.sin(th) == pytest.approx(1.01, abs=1e-12)
    with pytest.raises(ParameterError, match="too shallow"):
        contact_tilt(1.0, 0.5, 0.1)


@pytest.mark.parametrize("kw,match", [({"mu": -1}, "mu="), ({"clearance": 2.0}, "clearance="),
                                      ({"depth": float("nan")}, "depth="), ({"mu": 11}, "mu=")])
def test_slot_rejects_bad_values(kw: dict[str, float], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        Slot(**kw)
