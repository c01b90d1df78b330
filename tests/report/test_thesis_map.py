"""docs/thesis-map.md is generated from the report's claims; a stale committed file fails here."""

from __future__ import annotations

from pathlib import Path

from jostle.report.thesis_map import collect, main, render, thesis_refs

_DOC = Path(__file__).resolve().parents[2] / "docs" / "thesis-map.md"


def test_committed_thesis_map_is_current() -> None:
    want = render()
    have = _DOC.read_text(encoding="utf-8") if _DOC.is_file() else ""
    assert have == want, "docs/thesis-map.md is stale: run python -m jostle.report.thesis_map"


def test_check_mode_detects_staleness(tmp_path: Path) -> None:
    out = tmp_path / "map.md"
    assert main(["--out", str(out)]) == 0
    assert main(["--out", str(out), "--check"]) == 0
    out.write_text(out.read_text(encoding="utf-8") + "edited\n", encoding="utf-8")
    assert main(["--out", str(out), "--check"]) == 3


def test_map_links_claims_sections_code_and_tests() -> None:
    sections, claims = collect(["plane", "peg", "foundation", "planning"])
    by = {s.id: s for s in sections}
    a0 = by["plane/fig1.9"]
    assert "fig1.9/a0" in a0.claims and "figure 1.9" in a0.thesis
    assert ("jostle.continuous.plane.analysis.zero_velocity_radius",
            "src/jostle/continuous/plane/analysis.py") in a0.code
    assert "tests/continuous/plane/test_plane_loop.py" in a0.tests
    assert "tests/report/test_sections.py" in a0.tests  # the section's own test
    assert "§3.11" in by["planning-families"].thesis  # multi-guess, cited in its checks
    keys = {c.key: c for c in claims}
    assert keys["ch1.1/fast-quadrant-motions"].value == "3.0"
    assert "peg-experiment" in {s.id for s in sections
                                if "ch1.1/fast-quadrant-motions" in s.claims}


def test_thesis_refs_normalise() -> None:
    assert thesis_refs(["fig. 1.15 and figure 1.9", "§3.11 (ours)", "(ch. 1.1)",
                        "design §1.7"]) == {"figure 1.15", "figure 1.9", "§3.11", "ch. 1.1"}
