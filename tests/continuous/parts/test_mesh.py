"""3-D parts: box face probabilities by solid angle, trimesh's stable poses, sphere descent."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from jostle.continuous.parts.mesh import (
    Part3D,
    box_part,
    compare_with_trimesh,
    descent_distribution_3d,
    mesh_part,
    resting_distribution_3d,
)
from jostle.errors import ModelValidationError


def _face_solid_angle(a: float, b: float, d: float) -> float:
    """Solid angle of an a x b rectangle seen from distance d over its centre (closed form)."""
    return 4 * math.atan(a * b / (4 * d * math.sqrt(d * d + (a * a + b * b) / 4)))


@pytest.mark.parametrize("dims", [(1, 1, 1), (3, 2, 1), (5, 1, 1), (2, 7, 3)])
def test_box_face_pairs_by_solid_angle(dims: tuple[float, float, float]) -> None:
    a, b, c = dims
    d = resting_distribution_3d(box_part(f"box-{a}x{b}x{c}"))
    assert len(d.faces) == 6
    gold = {2: _face_solid_angle(a, b, c / 2), 1: _face_solid_angle(a, c, b / 2),
            0: _face_solid_angle(b, c, a / 2)}
    for f in d.faces:
        axis = int(np.argmax(np.abs(f.down)))
        assert f.probability == pytest.approx(gold[axis] / (4 * math.pi), abs=1e-13)
        assert f.height == pytest.approx(dims[axis] / 2, abs=1e-12)
    assert d.probabilities.sum() == pytest.approx(1.0, abs=1e-13)


def test_box_errors() -> None:
    with pytest.raises(ModelValidationError, match=re.escape("unknown 3-D part 'cube'")):
        box_part("cube")
    with pytest.raises(ModelValidationError, match="not strictly inside"):
        Part3D("x", box_part("box-1x1x1").vertices, np.array([2.0, 0, 0]))
    with pytest.raises(ModelValidationError, match="the vertices span no volume"):
        Part3D("x", np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float), np.zeros(3))


trimesh = pytest.importorskip("trimesh")
pytest.importorskip("networkx")


@pytest.mark.parametrize("seed", range(4))
def test_solid_angle_model_equals_trimesh(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = trimesh.convex.convex_hull(rng.normal(size=(25, 3)) * [3, 2, 1])
    part = Part3D("r", np.asarray(m.vertices), np.asarray(m.center_mass))
    c = compare_with_trimesh(part)
    assert c["trimesh_unmatched"] == 0.0 and c["max_abs_diff"] < 1e-12


def test_mesh_file_com_from_volume(tmp_path) -> None:  # type: ignore[no-untyped-def]
    cone = trimesh.creation.cone(1.0, 2.0, sections=32)
    path = tmp_path / "cone.stl"
    cone.export(path)
    part = mesh_part(str(path))
    # a solid cone's centre of mass is a quarter of the height above its base
    np.testing.assert_allclose(part.com, [0, 0, 0.5], atol=1e-9)
    d = resting_distribution_3d(part)
    base = [f for f in d.faces if f.down[2] < -0.999]
    assert len(base) == 1 and base[0].height == pytest.approx(0.5, abs=1e-9)
    open_ = tmp_path / "open.stl"
    trimesh.Trimesh(vertices=cone.vertices, faces=cone.faces[:-3]).export(open_)
    with pytest.raises(ModelValidationError, match="not watertight"):
        mesh_part(str(open_))


@pytest.mark.parametrize("dims", [(3, 2, 1), (5, 1, 1)])
def test_descent_on_the_sphere_agrees_for_boxes_within_its_accuracy(dims: tuple) -> None:
    part = box_part("box-{}x{}x{}".format(*dims))
    exact = resting_distribution_3d(part).probabilities
    d = descent_distribution_3d(part, n=3000)
    assert np.abs(d.probabilities - exact).max() <= d.accuracy
