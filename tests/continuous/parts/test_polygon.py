"""Parts: validation with one-line errors, centroid, hull, built-ins."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from jostle.continuous.parts import BUILTIN_PARTS, Part, builtin_part, convex_hull, polygon_centroid
from jostle.errors import ModelValidationError


def test_centroid_of_l_shape_by_decomposition() -> None:
    # two rectangles: [0,3]x[0,1] (area 3, centre (1.5, .5)) and [0,1]x[1,2] (area 1, (.5, 1.5))
    p = builtin_part("L-shape")
    assert p.area == pytest.approx(4.0, abs=1e-12)
    np.testing.assert_allclose(p.com, [(3 * 1.5 + 0.5) / 4, (3 * 0.5 + 1.5) / 4], atol=1e-12)
    assert not p.convex and len(p.hull) == 5


def test_winding_is_normalised_and_com_kept() -> None:
    cw = [[0, 0], [0, 1], [2, 1], [2, 0]]
    p = Part("cw", cw, com=[0.5, 0.5])
    area, _ = polygon_centroid(p.vertices)
    assert area == pytest.approx(2.0)
    assert p.com.tolist() == [0.5, 0.5] and p.com_given
    assert p.to_dict()["com"] == [0.5, 0.5]


def test_hull_drops_collinear_points() -> None:
    pts = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [1, 1], [0, 2]], float)
    assert sorted(convex_hull(pts).tolist()) == [0, 2, 3, 5]


@pytest.mark.parametrize(("verts", "com", "message"), [
    ([[0, 0], [1, 0]], None, "part 'x': 2 vertices; expected at least 3"),
    ([[0, 0], [1, 0], [math.nan, 1]], None, "part 'x': vertex 2 is [nan, 1.0]; expected finite"),
    ([[0, 0], [1, 0], [math.inf, 1]], None, "vertex 2 is [inf, 1.0]; expected finite numbers"),
    ([[0, 0], [1, 1], [1, 0], [0, 1]], None, "part 'x': edges 0 and 2 intersect; expected a simple"),
    ([[0, 0], [1, 0], [1, 0], [0, 1]], None, "vertices 1 and 2 coincide"),
    ([[0, 0], [1, 0], [2, 0]], None, "zero area"),
    ([[0, 0], [1, 0], [0, 1]], [2, 2], "centre of mass [2.0, 2.0] is not strictly inside"),
    ([[0, 0], [1, 0], [0, 1]], [0.5, 0.0], "centre of mass [0.5, 0.0] is not strictly inside"),
    ([[0, 0], [1, 0], [0, 1]], [0.1, math.nan], "com=[0.1, nan]; expected two finite numbers"),
])
def test_one_line_errors(verts: list, com: list | None, message: str) -> None:
    with pytest.raises(ModelValidationError, match=re.escape(message)) as exc:
        Part("x", verts, com)
    assert "\n" not in str(exc.value)


def test_touching_non_adjacent_edges_are_rejected() -> None:
    # a bow-tie whose waist is a shared vertex position (vertex 3 lies on edge 0)
    with pytest.raises(ModelValidationError, match="intersect"):
        Part("x", [[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]])


def test_builtins_and_unknown_name() -> None:
    assert len(BUILTIN_PARTS) == 6
    t = builtin_part("triangle-3-4-5")
    e = np.linalg.norm(np.roll(t.vertices, -1, axis=0) - t.vertices, axis=1)
    assert sorted(e.tolist()) == pytest.approx([3, 4, 5])
    assert builtin_part("ngon-12").n_vertices == 12
    assert builtin_part("rectangle-31x18").area == pytest.approx(builtin_part("thesis-peg").area)
    with pytest.raises(ModelValidationError, match=re.escape("unknown part 'blob'; expected a part")):
        builtin_part("blob")
    with pytest.raises(ModelValidationError, match="triangle inequality"):
        builtin_part("triangle-1-1-3")
    with pytest.raises(ModelValidationError, match="N=2"):
        builtin_part("ngon-2")


def test_repr_never_raises() -> None:
    assert repr(builtin_part("trapezoid")).startswith("Part('trapezoid'")
