"""The pymunk physics check: gentle drops agree with the quasi-static model, lively ones do not."""

from __future__ import annotations

import numpy as np
import pytest

from jostle.continuous.parts import builtin_part, polygon_centroid
from jostle.continuous.parts.physics import DropParams, physical_distribution, polygon_moment
from jostle.errors import ParameterError

pytest.importorskip("pymunk")


def test_polygon_moment_closed_forms() -> None:
    a, b = 3.0, 2.0
    v = np.array([[0, 0], [a, 0], [a, b], [0, b]], float)
    assert polygon_moment(v, np.array([a / 2, b / 2])) == pytest.approx(a * b * (a * a + b * b) / 12)
    # L-shape: parallel-axis sum of its two rectangles
    p = builtin_part("L-shape")
    c = np.asarray(p.com)
    i1 = 3 * (9 + 1) / 12 + 3 * float(((np.array([1.5, 0.5]) - c) ** 2).sum())
    i2 = 1 * (1 + 1) / 12 + 1 * float(((np.array([0.5, 1.5]) - c) ** 2).sum())
    assert polygon_moment(p.vertices, c) == pytest.approx(i1 + i2, rel=1e-12)
    assert polygon_centroid(p.vertices)[0] == pytest.approx(4.0)


def test_gentle_drops_match_quasi_static_lively_ones_depart() -> None:
    part = builtin_part("rectangle-2x1")
    gentle = physical_distribution(part, DropParams(restitution=0.0, height=0.0, spin=0.0),
                                   n_drops=1000, rng=3)
    lively = physical_distribution(part, DropParams(restitution=0.6, height=2.0),
                                   n_drops=1000, rng=3)
    assert gentle.unsettled < 20 and lively.unsettled < 20
    # multinomial noise of 1000 drops over 4 poses gives a total variation of about 0.02
    assert gentle.total_variation < 0.06
    assert lively.total_variation > 0.1 > gentle.total_variation
    # the departure favours the long edges (the deeper wells)
    qs = gentle.quasi_static.probabilities
    long_ = qs > 0.25
    assert lively.probabilities[long_].sum() > qs[long_].sum()
    d = lively.to_dict()
    assert d["model"] == "physics" and len(d["stable"]) == 4


def test_seeded_and_validated() -> None:
    part = builtin_part("triangle-3-4-5")
    a = physical_distribution(part, n_drops=60, rng=9)
    b = physical_distribution(part, n_drops=60, rng=9)
    assert np.array_equal(a.counts, b.counts)
    with pytest.raises(ParameterError, match=r"restitution=1\.5"):
        DropParams(restitution=1.5)
    with pytest.raises(ParameterError, match="n_drops=0"):
        physical_distribution(part, n_drops=0)
