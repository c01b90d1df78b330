"""Every built-in exact objective's optimum against exhaustive evaluation on a fine grid."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from jostle.design import build, run
from jostle.design.problems import (
    gear_attempts,
    part_pose_probability,
    plane_time,
    random_walk_time,
    sieve_attempts_bound,
)
from jostle.design.sensor import count_partitions, partitions, sensor_steps
from jostle.errors import ParameterError

TASKS = Path(__file__).resolve().parents[2] / "examples" / "tasks"


def test_part_shape_optimum_vs_fine_grid_and_closed_form():
    from jostle.continuous.parts import rectangle_long_edge_probability

    res = run("part-shape", budget=25)
    fine = max(part_pose_probability({"aspect": a, "com_x": 0.0, "com_y": y})
               for a in np.linspace(1, 3, 21) for y in np.linspace(-0.6, 0.6, 21))
    assert res.best_value >= fine - 1e-9
    assert res.best_value <= fine + 1e-9  # the optimum is the grid's corner (3, 0.6)
    for a in (1.0, 1.7, 3.0):  # centred rectangle: one long edge has (1/π) atan(L/S)
        assert part_pose_probability({"aspect": a, "com_x": 0.0, "com_y": 0.0}) == pytest.approx(
            rectangle_long_edge_probability(a, 1.0) / 2, abs=1e-12)
    shakes = run("part-shape", objective="shakes", budget=25)
    assert shakes.best_value == pytest.approx(1 / res.best_value, rel=1e-9)


def test_part_shape_interior_optimum_in_com_x():
    # along the long axis the basin of the bottom edge is widest with the centre of mass centred:
    # atan((L/2 - x)/h) + atan((L/2 + x)/h) is maximal at x = 0 (an interior optimum)
    res = run("part-shape", params=[("aspect", ("2",)), ("com_y", ("0",)), ("com_x", ("-0.5", "0.7"))],
              budget=15)
    assert res.method == "scalar"
    assert res.best_params["com_x"] == pytest.approx(0.0, abs=1e-4)
    fine = max(part_pose_probability({"aspect": 2.0, "com_x": x, "com_y": 0.0})
               for x in np.linspace(-0.5, 0.7, 241))
    assert res.best_value >= fine - 1e-12


def test_sieve_bound_optimum_vs_fine_grid_and_closed_form():
    from jostle.continuous.preimage.sieve import strip_bound_closed_form

    res = run("sieve-hole", budget=21)
    grid = np.linspace(0.4, 3.6, 81)
    vals = [sieve_attempts_bound({"hole": a, "period": 4.0, "cone_deg": 10.0}) for a in grid]
    assert res.best_value <= min(vals) + 1e-9
    assert res.best_params["hole"] == pytest.approx(grid[int(np.argmin(vals))], abs=1e-6)
    for a in (0.5, 2.0, 3.0):
        assert sieve_attempts_bound({"hole": a, "period": 4.0, "cone_deg": 10.0}) == pytest.approx(
            1 / strip_bound_closed_form(a, 4.0, math.radians(10.0), 4.0), rel=1e-9)


def test_plane_sensor_optimum_vs_fine_grid():
    res = run("plane-sensor", params=[("goal_radius", ("1",))], budget=9)
    grid = np.linspace(0.5, 4.0, 15)
    vals = [plane_time({"sigma_sense": s, "goal_radius": 1.0, "step": res.best_params["step"]})
            for s in grid]
    assert res.best_value <= min(vals) * (1 + 1e-9)
    assert np.all(np.diff(vals) > 0)  # a better sensor is always faster here: the optimum is 0.5
    assert res.best_params["sigma_sense"] == pytest.approx(0.5, abs=1e-6)


def test_random_walk_baseline_closed_form():
    # planar Bessel time [R² ln(r0/rg) - (r0² - rg²)/2]/σ² with σ² = L²(1/2 + σv²)
    L, sv = 2.0, 1 / 6
    s2 = L * L * (0.5 + sv * sv)
    want = (80.0**2 * math.log(20.0 / 1.0) - (400.0 - 1.0) / 2) / s2
    assert random_walk_time(goal_radius=1.0, step=L, start=20.0, outer=80.0,
                            sigma_vel=sv) == pytest.approx(want, rel=1e-12)


def test_gear_backlash_optimum_vs_grid():
    res = run("gear-backlash", budget=4)
    grid = np.linspace(0.1, 1.0, 7)
    vals = [gear_attempts({"backlash": b, "teeth_1": 20, "teeth_2": 30})[0] for b in grid]
    assert res.best_value <= min(vals) + 1e-12  # 1/p falls with the backlash: best at 1.0
    assert res.best_params["backlash"] == 1.0
    assert res.ci95 is not None and res.ci95[0] < res.best_value < res.ci95[1]


def test_partitions_enumerate_each_once():
    for n, k in ((4, 2), (5, 3), (6, 6)):
        labs = list(partitions(n, k))
        assert len(labs) == len(set(labs)) == count_partitions(n, k)
    assert count_partitions(4, 4) == 15  # Bell number B4


def test_sensor_partition_exhaustive_vs_brute_force():
    task = str(TASKS / "three-state.toml")
    res = run("sensor-partition", task=task, readings=2)
    brute = min(sensor_steps({"partition": p}, task=task) for p in ("s1,s2", "s1 | s2"))
    assert res.best_value == brute == 1.0  # fig. 1.17 with perfect sensing: one step
    assert res.lower_bound == 1.0
    one = run("sensor-partition", task=task, readings=1)
    assert one.best_value == 2.0  # the uniform strategy's 2 expected steps (fig. 1.17)


def test_sensor_partition_greedy_respects_bound_and_beats_one_reading():
    task = str(TASKS / "keys-arrangements.toml")
    one = run("sensor-partition", task=task, readings=1)
    assert one.best_value == pytest.approx(2.5, abs=1e-9)  # n/k = 5/2
    two = run("sensor-partition", task=task, readings=2)
    assert two.method == "greedy"
    assert two.lower_bound is not None and two.best_value >= two.lower_bound - 1e-9
    assert two.best_value < one.best_value  # one extra reading is worth something
    # greedy only accepts improving moves: every landscape point is no better than the optimum
    assert all(p.value >= two.best_value - 1e-12 for p in two.landscape)


def test_build_errors():
    with pytest.raises(ParameterError, match="expected one of sensor-partition"):
        build("nope")
    with pytest.raises(ParameterError, match="--objective='x' for part-shape"):
        build("part-shape", objective="x")
    with pytest.raises(ParameterError, match="expected --task FILE and --readings K"):
        build("sensor-partition")
    with pytest.raises(ParameterError, match="apply to sensor-partition"):
        build("sieve-hole", readings=2)


@pytest.mark.slow
def test_sensor_partition_exhaustive_keys_two_readings():
    # all 2^9 two-block partitions of the keys task (slow): the greedy value is an upper bound
    from jostle.design.sensor import partition_label
    from jostle.io import load_task

    path = str(TASKS / "keys-arrangements.toml")
    t = load_task(path)
    vals = [sensor_steps({"partition": partition_label(t, lab)}, task=path)
            for lab in itertools.islice(partitions(10, 2), None)]
    assert min(vals) <= run("sensor-partition", task=path, readings=2).best_value + 1e-12


def test_sensor_for_speedup_solves_the_ratio():
    from jostle.continuous.plane import DEFAULT_STEP
    from jostle.design.problems import sensor_for_speedup

    s10 = sensor_for_speedup(1.0, 10.0)
    s100 = sensor_for_speedup(1.0, 100.0)
    assert 0.5 < s100 < s10 < 400.0  # a 100x speed-up needs a better sensor than a 10x one
    ratio = plane_time({"sigma_sense": s100, "goal_radius": 1.0, "step": DEFAULT_STEP},
                       objective="ratio")
    assert ratio == pytest.approx(1 / 100, rel=1e-3)
    assert math.isinf(sensor_for_speedup(1.0, 1.01, high=20.0))  # every σ up to 20 beats 1.01x
