"""``jostle reproduce``: run every section provider, write index.html, results.json and figures."""

from __future__ import annotations

import html
import importlib
import json
import platform
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from jostle._atomic import atomic_write_text, json_safe
from jostle.report.framework import ReportContext, Section
from jostle.report.sections import PROVIDERS

__all__ = ["render_html", "reproduce"]


def reproduce(
    out_dir: str | Path,
    *,
    quick: bool = False,
    seed: int = 20261213,
    only: Sequence[str] | None = None,
    log: Callable[[str], None] = lambda msg: None,
) -> list[Section]:
    """Build the report in ``out_dir`` and return its sections.

    Each provider in :data:`jostle.report.sections.PROVIDERS` runs in turn; one that raises is
    recorded as a failed section (with the error) rather than aborting the report.  The HTML and
    JSON are written atomically at the end (and after each provider, so a long run shows progress).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ctx = ReportContext(out_dir=out, quick=quick, seed=seed, log=log)
    sections: list[Section] = []
    topics = [t for t in PROVIDERS if only is None or t in only]
    if only is not None:
        unknown = sorted(set(only) - set(PROVIDERS))
        if unknown:
            from jostle.errors import ParameterError

            raise ParameterError(f"--only {','.join(unknown)}: expected topics from {list(PROVIDERS)}")
    t_all = time.perf_counter()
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
        log(f"[{k}/{len(topics)}] {topic}: {len(new)} section(s) in {dt:.1f} s")
        _write(out, sections, quick=quick, seed=seed, elapsed=time.perf_counter() - t_all)
    _write(out, sections, quick=quick, seed=seed, elapsed=time.perf_counter() - t_all)
    return sections


def _write(out: Path, sections: list[Section], *, quick: bool, seed: int, elapsed: float) -> None:
    from jostle import __version__

    meta = {"jostle": __version__, "quick": quick, "seed": seed, "seconds": round(elapsed, 2),
            "python": platform.python_version(), "machine": platform.machine(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    doc = {"meta": meta, "sections": [s.to_dict() for s in sections],
           "summary": {"sections": len(sections),
                       "checks": sum(len(s.checks) for s in sections),
                       "failed_checks": sum(not c.passed for s in sections for c in s.checks),
                       "failed_sections": [s.id for s in sections if not s.passed]}}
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
"""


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
        f"<p><b>{summ['sections']}</b> sections, <b>{summ['checks']}</b> checks, "
        + (f"<span class='fail'>{summ['failed_checks']} failed</span>"
           if summ["failed_checks"] or summ["failed_sections"]
           else "<span class='pass'>all passed</span>") + "</p>",
        "<ol class='toc'>",
    ]
    for s in doc["sections"]:
        mark = "pass" if s["passed"] else "fail"
        parts.append(f"<li><a href='#{html.escape(s['id'])}'>{html.escape(s['title'])}</a> "
                     f"<span class='{mark}'>{'✓' if s['passed'] else '✗'}</span></li>")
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
            parts.append("<table><tr><th>check</th><th>computed</th><th>expected</th>"
                         "<th>tolerance</th><th>source</th><th></th></tr>")
            for c in s["checks"]:
                mark = "<span class='pass'>pass</span>" if c["passed"] else \
                    "<span class='fail'>FAIL</span>"
                parts.append(f"<tr><td>{_cell(c['name'])}</td><td>{_cell(c['computed'])}</td>"
                             f"<td>{_cell(c['expected'])}</td><td>{_cell(c['tolerance'])}</td>"
                             f"<td>{_cell(c['where'])}</td><td>{mark}</td></tr>")
            parts.append("</table>")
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
