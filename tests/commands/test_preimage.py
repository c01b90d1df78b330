"""``jostle preimage``: machine-readable shapes, text output, errors (in-process)."""

from __future__ import annotations

import json
import math

import pytest

from jostle.cli import main


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_sieve_json_shape_matches_the_issue(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, ["preimage", "sieve", "--hole", "1", "--period", "4", "--cone-deg", "30",
                       "--height", "2", "--trials", "4000", "--json"])
    assert list(d) == ["perfect", "strong_preimage_bound", "monte_carlo"]
    assert list(d["monte_carlo"]) == ["p", "ci95"]
    assert d["perfect"] == pytest.approx(0.25)
    # a^2 / (4 b H tan 30°) = 1 / (32 tan 30°) = 0.0541266 (thesis-notes §6)
    assert d["strong_preimage_bound"] == pytest.approx(1 / (32 * math.tan(math.radians(30))))
    lo, hi = d["monte_carlo"]["ci95"]
    assert lo <= d["monte_carlo"]["p"] <= hi
    assert lo > d["strong_preimage_bound"]


def test_sieve_is_reproducible_and_text(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["preimage", "sieve", "--hole", "1", "--period", "4", "--trials", "500", "--seed", "3",
            "--json"]
    assert _json(capsys, argv) == _json(capsys, argv)
    assert main(["preimage", "sieve", "--hole", "1", "--period", "4", "--trials", "300"]) == 0
    out = capsys.readouterr().out
    assert "strong-preimage bound" in out and "seed 0" in out


def test_gears_json_p_from_the_collision_geometry(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, ["preimage", "gears", "--teeth", "20", "30", "--json"])
    assert list(d)[:6] == ["p", "p_se", "expected_attempts", "stripes", "torus_components",
                           "slope"]
    assert d["stripes"] == 50 and d["torus_components"] == 10  # n1 + n2 and gcd(n1, n2)
    assert d["slope"] == pytest.approx(-20 / 30)
    assert d["expected_attempts"] == pytest.approx(1 / d["p"])
    # involute conjugate action: p = b / (pi m) at the default backlash 0.5; tolerance 5 se plus
    # the line-spacing and chord biases (as in the model tests)
    assert d["conjugate_p"] == pytest.approx(0.5 / math.pi)
    assert abs(d["p"] - 0.5 / math.pi) <= 5 * d["p_se"] + (2 * d["dy"] + 4e-4) / math.pi
    assert (d["teeth"], d["profile"], d["backlash"], d["grid"]) == ([20, 30], "involute", 0.5,
                                                                     128)


def test_gears_backlash_moves_p(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["preimage", "gears", "--teeth", "12", "20", "--grid", "48", "--json"]
    ps = [_json(capsys, [*argv, "--backlash", b])["p"] for b in ("0.1", "0.4", "0.8")]
    assert ps[0] < ps[1] < ps[2]
    t = _json(capsys, [*argv, "--profile", "trapezoid", "--backlash", "0.8"])
    assert t["conjugate_p"] is None and t["p"] < ps[2]


def test_gears_text_with_loop_and_plot(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    png = tmp_path / "g.png"
    assert main(["preimage", "gears", "--teeth", "12", "20", "--grid", "48", "--loop", "300",
                 "--plot", str(png)]) == 0
    cap = capsys.readouterr()
    assert "simulated loop" in cap.out and png.stat().st_size > 1000
    assert "wrote" in cap.err
    d = _json(capsys, ["preimage", "gears", "--teeth", "12", "20", "--grid", "48", "--loop",
                       "500", "--json"])
    assert d["loop"]["n_episodes"] == 500 and d["loop"]["censored"] == 0


@pytest.mark.parametrize(("extra", "needle"), [
    (["--teeth", "2", "30"], "teeth=(2, 30)"),
    (["--teeth", "20", "30", "--backlash", "-1"], "backlash=-1.0"),
    (["--teeth", "20", "30", "--backlash", "4"], "backlash=4.0"),
    (["--teeth", "20", "30", "--profile", "cycloid"], "profile='cycloid'"),
    (["--teeth", "20", "30", "--pressure-angle", "50"], "pressure_angle_deg=50.0"),
    (["--teeth", "20", "30", "--grid", "2"], "grid=2"),
    (["--teeth", "20", "30", "--dy", "0"], "dy=0.0"),
    (["--teeth", "20", "30", "--loop", "-3"], "--loop=-3"),
    (["--teeth", "20", "30", "--grid", "4096", "--dy", "0.0001"], "expected at most"),
])
def test_gears_errors_are_one_line(capsys: pytest.CaptureFixture[str], extra: list[str],
                                   needle: str) -> None:
    assert main(["preimage", "gears", *extra]) == 1
    err = capsys.readouterr().err
    assert err.startswith("jostle: error: ") and err.count("\n") == 1
    assert needle in err


def test_sieve_plots(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    a, b = tmp_path / "s.png", tmp_path / "f.png"
    assert main(["preimage", "sieve", "--hole", "1", "--period", "4", "--trials", "200",
                 "--plot", str(a), "--field-plot", str(b)]) == 0
    capsys.readouterr()
    assert a.stat().st_size > 1000 and b.stat().st_size > 1000


def test_nonuniform(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, ["preimage", "nonuniform", "--trials", "500", "--json"])
    assert d["local_type_two"] == pytest.approx(0.1)
    assert d["randomized"] == pytest.approx(0.25)


def test_backchain(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    d = _json(capsys, ["preimage", "backchain", "--directions", "4", "--json"])
    assert d["guaranteed"] is True and d["chain_deg"] == [0.0, 270.0]
    png = tmp_path / "b.png"
    assert main(["preimage", "backchain", "--directions", "4", "--start", "0.5", "4", "9.5", "5",
                 "--loop", "500", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "expected trials 3" in out and png.stat().st_size > 1000


def test_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["preimage", "sieve", "--hole", "5", "--period", "4"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("jostle: error: hole=5.0") and err.count("\n") == 1
    assert main(["preimage", "sieve", "--period", "4"]) == 2  # --hole is required
    assert main(["preimage", "backchain", "--start", "1", "1", "1", "2"]) == 1
    assert "positive area" in capsys.readouterr().err
