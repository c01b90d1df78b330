"""``jostle reproduce``: run every section provider, write index.html, results.json and figures."""

from __future__ import annotations

import html
import importlib
import json
import os
import platform
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from jostle._atomic import atomic_write_text, json_safe
from jostle._validate import umask
from jostle.report.framework import ReportContext, Section
from jostle.report.sections import PROVIDERS

__all__ = ["headline", "render_html", "reproduce", "summary"]


#: Marker file of a report folder: only a folder holding it (or results.json) may be replaced.
_MARKER = ".jostle-report"


def _check_out(out: Path) -> None:
    """Refuse to replace a path that is a file, or a folder neither empty nor a jostle report."""
    from jostle.errors import ParameterError

    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out={str(out)!r}: is a file; expected a directory")
    if out.is_dir() and any(out.iterdir()) and not (
            (out / _MARKER).exists() or (out / "results.json").exists()):
        raise ParameterError(
            f"--out={str(out)!r}: exists and is not a jostle report folder (no results.json); "
            "expected a new, empty or report folder (it is replaced when the run completes)")


def _swap_in(staging: Path, out: Path) -> None:
    """Put the finished ``staging`` folder at ``out``; the previous report is removed after."""
    import shutil
    import tempfile

    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, old / out.name)
        os.replace(staging, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(staging, out)


def reproduce(
    out_dir: str | Path,
    *,
    quick: bool = False,
    seed: int = 20261213,
    only: Sequence[str] | None = None,
    log: Callable[[str], None] = lambda msg: None,
    refit: bool = False,
) -> list[Section]:
    """Build the report in ``out_dir`` and return its sections.

    Each provider in :data:`jostle.report.sections.PROVIDERS` runs in turn; one that raises is
    recorded as a failed section (with the error) rather than aborting the report.  The HTML and
    JSON are written atomically at the end (and after each provider, so a long run shows progress).
    ``refit`` re-runs every cached calibration fit (:attr:`ReportContext.refit`).

    Everything is written into a fresh staging folder beside ``out_dir`` (``.NAME.staging-*``,
    with ``meta.complete = false`` until the end), which replaces ``out_dir`` only once every
    provider has run: an interrupted run leaves the previous report untouched, and figures of an
    older run never sit beside new ones.  ``meta`` records ``complete``, the ``topics`` asked
    for and the ``topics_run``.

    Raises
    ------
    ParameterError
        For an unknown topic in ``only``, or an ``out_dir`` that is a file, or a folder that is
        neither empty nor a jostle report (it would be replaced).
    """
    import tempfile

    out = Path(out_dir)
    sections: list[Section] = []
    topics = [t for t in PROVIDERS if only is None or t in only]
    if only is not None:
        unknown = sorted(set(only) - set(PROVIDERS))
        if unknown:
            from jostle.errors import ParameterError

            raise ParameterError(f"--only {','.join(unknown)}: expected topics from {list(PROVIDERS)}")
    # staging (issue 12): build beside out, swap in only when complete
    _check_out(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
    os.chmod(staging, 0o777 & ~umask())  # mkdtemp gives 0700; the report follows the umask
    atomic_write_text(staging / _MARKER, "a jostle reproduce report folder\n")
    ctx = ReportContext(out_dir=staging, quick=quick, seed=seed, log=log, refit=refit)
    run: list[str] = []
    t_all = time.perf_counter()
    try:
        for k, topic in enumerate(topics, 1):
            try:
                mod = importlib.import_module(f"jostle.report.sections.{topic}")
            except ModuleNotFoundError as exc:
                if exc.name == f"jostle.report.sections.{topic}":
                    log(f"[{k}/{len(topics)}] {topic}: not built yet, skipped")
                    continue
                raise
            log(f"[{k}/{len(topics)}] {topic} ...")
            t0 = time.perf_counter()
            try:
                new = mod.build(ctx)
            except Exception as exc:  # a failing provider is a failed section, not a crash
                new = [Section(id=f"{topic}/error", title=f"{topic}: provider failed",
                               claim="", thesis="", ours={}, model="", command="",
                               error=f"{type(exc).__name__}: {exc}",
                               notes=traceback.format_exc(limit=6))]
            dt = time.perf_counter() - t0
            for s in new:
                if not s.seconds:
                    s.seconds = dt / max(len(new), 1)
            sections.extend(new)
            run.append(topic)
            log(f"[{k}/{len(topics)}] {topic}: {len(new)} section(s) in {dt:.1f} s")
            _write(staging, sections, quick=quick, seed=seed, refit=refit,
                   elapsed=time.perf_counter() - t_all, complete=False, topics=topics, run=run)
        _write(staging, sections, quick=quick, seed=seed, refit=refit,
               elapsed=time.perf_counter() - t_all, complete=True, topics=topics, run=run)
        _swap_in(staging, out)
    except BaseException:
        log(f"interrupted: the previous report in {out} is untouched; the partial one is in "
            f"{staging} (meta.complete = false)")
        raise
    return sections


def summary(sections: Sequence[Section]) -> dict[str, Any]:
    """The report's counts: sections, checks by kind and role, failures."""
    checks = [c for s in sections for c in s.checks]
    roles: dict[str, int] = {}
    for c in checks:
        if c.role:
            roles[c.role] = roles.get(c.role, 0) + 1
    return {"sections": len(sections),
            "checks": len(checks),
            "predictions": sum(c.kind == "prediction" for c in checks),
            "calibrations": sum(c.kind == "calibration" for c in checks),
            "roles": dict(sorted(roles.items())),
            "calibrated_parameters": sum(len(s.calibrated) for s in sections),
            "failed_checks": sum(not c.passed for c in checks),
            "failed_sections": [s.id for s in sections if not s.passed]}


def headline(summ: dict[str, Any]) -> str:
    """One line: ``"264 checks: 231 predictions, 33 calibrations, all passed"``."""
    state = ("all passed" if not summ["failed_checks"] and not summ["failed_sections"]
             else f"{summ['failed_checks']} failed"
             + (f", {len(summ['failed_sections'])} section(s) failing"
                if summ["failed_sections"] else ""))
    return (f"{summ['checks']} checks: {summ['predictions']} predictions, "
            f"{summ['calibrations']} calibrations, {state}")


def _write(out: Path, sections: list[Section], *, quick: bool, seed: int, refit: bool,
           elapsed: float, complete: bool = True, topics: Sequence[str] = (),
           run: Sequence[str] = ()) -> None:
    from jostle import __version__

    meta = {"jostle": __version__, "quick": quick, "refit": refit, "seed": seed,
            "seconds": round(elapsed, 2),
            "python": platform.python_version(), "machine": platform.machine(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "complete": complete, "topics": list(topics), "topics_run": list(run)}
    summ = summary(sections)
    summ["headline"] = headline(summ)
    doc = {"meta": meta, "sections": [s.to_dict() for s in sections], "summary": summ}
    atomic_write_text(out / "results.json", json.dumps(json_safe(doc), indent=2) + "\n")
    atomic_write_text(out / "index.html", render_html(doc))


def _cell(x: Any) -> str:
    if isinstance(x, float):
        return html.escape(f"{x:.6g}")
    return html.escape(str(x))


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#1d2330;line-height:1.45}
h1{margin-bottom:.2em} .meta{color:#667;font-size:.9em}
section{border-top:1px solid #dde;padding:1em 0}
.claim{background:#f4f6fb;border-left:4px solid #5b7bd5;padding:.5em .8em;margin:.5em 0}
.thesis{color:#444} table{border-collapse:collapse;margin:.5em 0;font-size:.92em}
td,th{border:1px solid #ccd;padding:.25em .6em;text-align:right} th{background:#eef}
td:first-child,th:first-child{text-align:left}
.pass{color:#17803d;font-weight:600}.fail{color:#b3261e;font-weight:700}
code,pre{background:#f6f6f8;padding:.1em .3em;border-radius:3px;font-size:.9em}
pre{padding:.6em;overflow-x:auto} img{max-width:100%;border:1px solid #eee;margin:.3em 0}
nav a{margin-right:.8em} .toc li{margin:.15em 0}
tr.calibration td{background:#fff6e0} td.kind{text-align:left;font-size:.85em;color:#555}
.calib{background:#fffaf0;border-left:4px solid #d59b2b;padding:.4em .8em;margin:.5em 0}
.headline{font-size:1.1em}
"""


_ROLE_NAMES = {"solver-check": "solver checks", "derivation": "derivations",
               "consistency": "consistency checks"}


def render_html(doc: dict[str, Any]) -> str:
    """Render the report dictionary (as written to results.json) to a static HTML page."""
    meta = doc["meta"]
    summ = doc["summary"]
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<title>jostle reproduce: Erdmann 1989, recomputed</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>jostle reproduce</h1>",
        "<p>M. Erdmann, <i>On Probabilistic Strategies for Robot Tasks</i>, MIT 1989: each section "
        "states a claim, the thesis's figure where it gives one, the figure jostle computes from "
        "the model, and the model and command that produced it.</p>",
        f"<p class='meta'>jostle {html.escape(str(meta['jostle']))} · "
        f"{'quick run' if meta['quick'] else 'full run'} · seed {meta['seed']} · "
        f"{meta['seconds']} s · {html.escape(meta['created'])}</p>",
        f"<p class='headline'><b>{summ['sections']}</b> sections, "
        f"<span class='{'fail' if summ['failed_checks'] or summ['failed_sections'] else 'pass'}'>"
        f"{html.escape(summ.get('headline') or headline(summ))}</span>"
        + "".join(f" · {n} {html.escape(_ROLE_NAMES.get(r, r))}"
                  for r, n in summ.get("roles", {}).items())
        + " (roles refining the kind)</p>",
        "<p class='meta'>A <b>calibration</b> is the figure a fitted parameter was chosen to "
        "meet: it passes by construction and is no evidence for the model.  Everything else is "
        "a <b>prediction</b>.  Each section lists its calibrated parameters with the fit that "
        "produced them (run by code in this report, or cached in the model and re-run by "
        "<code>jostle reproduce --refit</code>).</p>",
        "" if meta.get("complete", True) else (
            "<p class='fail'>INCOMPLETE run: "
            f"{len(meta.get('topics_run', []))} of {len(meta.get('topics', []))} topics ran "
            f"({html.escape(', '.join(meta.get('topics_run', [])))}); this is not the whole "
            "report.</p>"),
        "<ol class='toc'>",
    ]
    for s in doc["sections"]:
        mark = "pass" if s["passed"] else "fail"
        n_cal = sum(c.get("kind") == "calibration" for c in s["checks"])
        n_pred = len(s["checks"]) - n_cal
        extra = (f" <span class='meta'>({n_pred} prediction{'s' if n_pred != 1 else ''}, "
                 f"{n_cal} calibration{'s' if n_cal != 1 else ''})</span>" if n_cal else "")
        parts.append(f"<li><a href='#{html.escape(s['id'])}'>{html.escape(s['title'])}</a> "
                     f"<span class='{mark}'>{'✓' if s['passed'] else '✗'}</span>{extra}</li>")
    parts.append("</ol>")
    for s in doc["sections"]:
        parts.append(f"<section id='{html.escape(s['id'])}'><h2>{html.escape(s['title'])}</h2>")
        if s["claim"]:
            parts.append(f"<div class='claim'><b>Claim.</b> {html.escape(s['claim'])}</div>")
        if s["thesis"]:
            parts.append(f"<p class='thesis'><b>Thesis:</b> {html.escape(s['thesis'])}</p>")
        if s.get("error"):
            parts.append(f"<p class='fail'>Error: {html.escape(s['error'])}</p>")
            if s.get("notes"):
                parts.append(f"<pre>{html.escape(s['notes'])}</pre>")
        if s["checks"]:
            parts.append("<table><tr><th>check</th><th>kind</th><th>computed</th>"
                         "<th>expected</th><th>lands at</th><th>tolerance</th><th>source</th>"
                         "<th></th></tr>")
            for c in s["checks"]:
                mark = "<span class='pass'>pass</span>" if c["passed"] else \
                    "<span class='fail'>FAIL</span>"
                kind = c.get("kind", "prediction")
                label = kind + (f" ({c['role']})" if c.get("role") else "")
                dev = c.get("deviation")
                dev_s = "" if dev is None else f"{dev:+.3g}"
                parts.append(f"<tr class='{kind}'><td>{_cell(c['name'])}</td>"
                             f"<td class='kind'>{html.escape(label)}</td>"
                             f"<td>{_cell(c['computed'])}</td>"
                             f"<td>{_cell(c['expected'])}</td><td>{html.escape(dev_s)}</td>"
                             f"<td>{_cell(c['tolerance'])}</td>"
                             f"<td>{_cell(c['where'])}</td><td>{mark}</td></tr>")
            parts.append("</table>")
        if s.get("calibrated"):
            parts.append("<div class='calib'><b>Calibrated parameters</b> (fitted to a thesis "
                         "figure; the checks of that figure are calibrations):<table><tr>"
                         "<th>parameter</th><th>value</th><th>target claim</th><th>fit</th>"
                         "<th>range</th><th>objective</th><th>evaluations</th><th>seed</th>"
                         "</tr>")
            for cp in s["calibrated"]:
                f = cp["fit"]
                rng = f"[{f['range'][0]:g}, {f['range'][1]:g}]"
                fit_s = f"{f['method']}; raw optimum {f['optimum']:.4g}" + (
                    f", rounded to {f['resolution']:g}" if f.get("resolution") else "") + (
                    f"; {f['budget']}" if f.get("budget") else "")
                obj = f"{f['objective']} = {f['objective_value']:.4g}"
                parts.append(f"<tr><td>{_cell(cp['name'])}</td><td>{_cell(cp['value'])}</td>"
                             f"<td>{_cell(cp['target'])}</td><td>{html.escape(fit_s)}</td>"
                             f"<td>{html.escape(rng)}</td><td>{html.escape(obj)}</td>"
                             f"<td>{f['evaluations']}</td><td>{_cell(f.get('seed'))}</td></tr>")
                if cp.get("note"):
                    parts.append(f"<tr><td colspan='8'>{html.escape(cp['note'])}</td></tr>")
            parts.append("</table></div>")
        if s["table"]:
            parts.append("<table>")
            for i, row in enumerate(s["table"]):
                tag = "th" if i == 0 else "td"
                parts.append("<tr>" + "".join(f"<{tag}>{_cell(x)}</{tag}>" for x in row) + "</tr>")
            parts.append("</table>")
        for f in s["figures"]:
            parts.append(f"<img src='{html.escape(f)}' alt='{html.escape(f)}'>")
        if s["ours"]:
            parts.append("<details><summary>our figures (JSON)</summary><pre>"
                         + html.escape(json.dumps(s["ours"], indent=1)[:20000]) + "</pre></details>")
        if s["notes"] and not s.get("error"):
            parts.append(f"<p>{html.escape(s['notes'])}</p>")
        if s["model"]:
            parts.append(f"<p><b>Model:</b> {html.escape(s['model'])}</p>")
        if s["command"]:
            parts.append(f"<p><b>Command:</b> <code>{html.escape(s['command'])}</code></p>")
        parts.append(f"<p class='meta'>{s['seconds']} s</p></section>")
    parts.append("</body></html>\n")
    return "\n".join(parts)
