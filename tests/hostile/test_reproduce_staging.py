"""``jostle reproduce`` swaps a complete report in, never a partial one (issue 12, item 6)."""

from __future__ import annotations

import json
import sys
import types
from pathlib import Path

import pytest

from jostle.errors import ParameterError
from jostle.report import reproduce as rp
from jostle.report.framework import ReportContext, Section


def _provider(name: str, *, fail: type[BaseException] | None = None, figure: str | None = None,
              ) -> types.ModuleType:
    mod = types.ModuleType(f"jostle.report.sections.{name}")

    def build(ctx: ReportContext) -> list[Section]:
        if fail is not None:
            raise fail()
        figs = []
        if figure is not None:
            p = ctx.figure_path(figure)
            p.write_bytes(b"png")
            figs.append(ctx.rel(p))
        return [Section(id=f"{name}/one", title=name, claim="c", thesis="t", ours={"x": 1},
                        model="m", command="cmd", figures=figs)]

    mod.build = build  # type: ignore[attr-defined]
    return mod


@pytest.fixture
def providers(monkeypatch: pytest.MonkeyPatch) -> object:
    def install(mods: dict[str, types.ModuleType]) -> None:
        for name, mod in mods.items():
            monkeypatch.setitem(sys.modules, f"jostle.report.sections.{name}", mod)
        monkeypatch.setattr(rp, "PROVIDERS", tuple(mods))

    return install


def test_complete_run_records_meta_and_removes_stale_figures(tmp_path: Path,
                                                              providers: object) -> None:
    out = tmp_path / "report"
    providers({"a": _provider("a", figure="old.png"), "b": _provider("b")})  # type: ignore[operator]
    rp.reproduce(out)
    meta = json.loads((out / "results.json").read_text())["meta"]
    assert meta["complete"] is True and meta["topics"] == ["a", "b"]
    assert meta["topics_run"] == ["a", "b"]
    assert (out / "figures" / "old.png").exists()
    providers({"a": _provider("a", figure="new.png")})  # type: ignore[operator]
    rp.reproduce(out)
    assert (out / "figures" / "new.png").exists()
    assert not (out / "figures" / "old.png").exists()  # no figure of an older run beside new ones
    assert not list(tmp_path.glob(".report.*"))  # staging and old folders cleaned up
    assert "INCOMPLETE" not in (out / "index.html").read_text()


def test_interrupted_run_leaves_previous_report_untouched(tmp_path: Path,
                                                          providers: object) -> None:
    out = tmp_path / "report"
    providers({"a": _provider("a"), "b": _provider("b")})  # type: ignore[operator]
    rp.reproduce(out)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    providers({"a": _provider("a"), "b": _provider("b", fail=KeyboardInterrupt)})  # type: ignore[operator]
    with pytest.raises(KeyboardInterrupt):
        rp.reproduce(out)
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    (staging,) = tmp_path.glob(".report.staging-*")
    partial = json.loads((staging / "results.json").read_text())
    assert partial["meta"]["complete"] is False and partial["meta"]["topics_run"] == ["a"]
    assert "INCOMPLETE run: 1 of 2 topics ran" in (staging / "index.html").read_text()


def test_refuses_to_replace_a_folder_that_is_not_a_report(tmp_path: Path,
                                                          providers: object) -> None:
    providers({"a": _provider("a")})  # type: ignore[operator]
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    with pytest.raises(ParameterError, match="is not a jostle report folder"):
        rp.reproduce(home)
    assert (home / "thesis.tex").read_text() == "precious"
    afile = tmp_path / "afile"
    afile.write_text("")
    with pytest.raises(ParameterError, match="is a file; expected a directory"):
        rp.reproduce(afile)
    empty = tmp_path / "empty"
    empty.mkdir()
    rp.reproduce(empty)
    assert json.loads((empty / "results.json").read_text())["meta"]["complete"] is True
