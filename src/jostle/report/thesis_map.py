"""Generate ``docs/thesis-map.md``: thesis section or figure -> code -> report section -> tests.

The map is read off the report's own sources, statically (nothing is run or imported): for every
section module in :data:`jostle.report.sections.PROVIDERS`, each top-level builder function (with
the module's helper functions it calls) gives

- the report sections it builds (the ``Section(id=..., title=...)`` calls),
- the claims it checks (``CLAIMS["..."]`` and inline ``Claim(...)``; key, where, stated value),
- the thesis places its strings cite (``§3.11``, ``figure 1.9``, ``ch. 5``, ``thesis-ch1.txt``
  lines),
- the jostle functions and classes it imports (the code computing the figures; plotting and the
  report's own framework left out), resolved to the file that defines them,
- the tests: those importing the section module (``tests/report/``) and every test file that
  imports one of those definitions.

Run ``python -m jostle.report.thesis_map`` to rewrite the file, ``--check`` to fail (exit 3)
when the committed file is stale; ``tests/report/test_thesis_map.py`` runs the check.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ClaimRef", "SectionRef", "collect", "main", "render"]

_SRC = Path(__file__).resolve().parents[2]  # .../src
_ROOT = _SRC.parent
_DEFAULT_OUT = _ROOT / "docs" / "thesis-map.md"

_REF_PATTERNS = (
    (re.compile(r"(?<!design )(?<!design-notes )§\s?(\d+(?:\.\d+)*)"), "§{}"),
    (re.compile(r"\b[Ff]ig(?:ure|s?\.)?\s?(\d+\.\d+)"), "figure {}"),
    (re.compile(r"\b(?:ch\.|chapter)\s?(\d+(?:\.\d+)?)"), "ch. {}"),
)
_EXCLUDED_PREFIXES = ("jostle.plotting", "jostle.report.framework", "jostle.report.sections",
                      "jostle.report.reproduce", "jostle._")
#: A definition imported by more test files than this is infrastructure (tested everywhere): it
#: does not attribute tests to a section.
_MAX_TEST_FILES = 6


@dataclass
class ClaimRef:
    """A thesis claim the report checks."""

    key: str
    where: str
    text: str
    value: str
    module: str
    builders: set[str] = field(default_factory=set)


@dataclass
class SectionRef:
    """A report section and where its figures come from."""

    id: str
    title: str
    module: str
    builder: str
    claims: set[str] = field(default_factory=set)
    thesis: set[str] = field(default_factory=set)
    code: set[tuple[str, str]] = field(default_factory=set)  # (dotted name, file)
    tests: set[str] = field(default_factory=set)


def _module_file(module: str) -> Path | None:
    base = _SRC.joinpath(*module.split("."))
    for p in (base.with_suffix(".py"), base / "__init__.py"):
        if p.is_file():
            return p
    return None


_PARSED: dict[Path, ast.Module] = {}


def _parse(path: Path) -> ast.Module:
    if path not in _PARSED:
        _PARSED[path] = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return _PARSED[path]


def _resolve(module: str, name: str, depth: int = 0) -> tuple[str, str]:
    """``(defining module.name, file relative to the repo)`` by following re-exports statically."""
    path = _module_file(module)
    if path is None or depth > 6:
        return f"{module}.{name}", ""
    tree = _parse(path)
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) \
                and node.name == name:
            return f"{module}.{name}", path.relative_to(_ROOT).as_posix()
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id == name for t in targets):
                return f"{module}.{name}", path.relative_to(_ROOT).as_posix()
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            for a in node.names:
                if (a.asname or a.name) == name:
                    src = _absolute(node, module, is_pkg=path.name == "__init__.py")
                    if src is not None:
                        return _resolve(src, a.name, depth + 1)
    sub = f"{module}.{name}"
    if _module_file(sub) is not None:  # a submodule
        p = _module_file(sub)
        assert p is not None
        return sub, p.relative_to(_ROOT).as_posix()
    return f"{module}.{name}", path.relative_to(_ROOT).as_posix()


def _absolute(node: ast.ImportFrom, module: str, *, is_pkg: bool) -> str | None:
    if node.level == 0:
        return node.module
    parts = module.split(".")
    base = parts if is_pkg else parts[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def _strings(node: ast.AST) -> Iterable[str]:
    for n in ast.walk(node):
        if isinstance(n, ast.Constant) and isinstance(n.value, str):
            yield n.value


def thesis_refs(texts: Iterable[str]) -> set[str]:
    """The thesis places cited in ``texts`` (normalised: ``§3.11``, ``figure 1.9``, ``ch. 5``)."""
    out: set[str] = set()
    for t in texts:
        for pat, fmt in _REF_PATTERNS:
            for m in pat.finditer(t):
                out.add(fmt.format(m.group(1)))
    return out


def _call_name(node: ast.Call) -> str:
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def _const(node: ast.AST | None) -> str:
    if node is None:
        return ""
    if isinstance(node, ast.Constant):
        return str(node.value)
    return ast.unparse(node)


def _claim_fields(call: ast.Call, consts: dict[str, str] | None = None) -> dict[str, str]:
    names = ("key", "where", "text", "value")
    consts = consts or {}

    def val(a: ast.AST) -> str:
        if isinstance(a, ast.Name) and a.id in consts:
            return consts[a.id]
        return _const(a)

    out = {k: val(a) for k, a in zip(names, call.args)}
    for kw in call.keywords:
        if kw.arg in names:
            out[kw.arg] = val(kw.value)
    return out


def _local_consts(fn: ast.AST) -> dict[str, str]:
    """Names assigned a string constant in ``fn`` (e.g. ``where = "§1.2.3 ..."``)."""
    out: dict[str, str] = {}
    for n in ast.walk(fn):
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant) \
                and isinstance(n.value.value, str):
            for t in n.targets:
                if isinstance(t, ast.Name):
                    out[t.id] = n.value.value
    return out


def _imports(nodes: Iterable[ast.AST], module: str) -> dict[str, tuple[str, str]]:
    """Local name -> (source module, imported name) for ``from jostle... import`` statements."""
    out: dict[str, tuple[str, str]] = {}
    for n in nodes:
        for m in ast.walk(n):
            if isinstance(m, ast.ImportFrom):
                src = _absolute(m, module, is_pkg=False)
                if src and src.startswith("jostle"):
                    for a in m.names:
                        out[a.asname or a.name] = (src, a.name)
    return out


def _closure(funcs: dict[str, ast.FunctionDef], name: str, seen: set[str]) -> set[str]:
    """``name`` and the module's functions it calls, transitively."""
    seen.add(name)
    for n in ast.walk(funcs[name]):
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) \
                and n.func.id in funcs and n.func.id not in seen:
            _closure(funcs, n.func.id, seen)
    return seen


_IMPORT_RE = re.compile(r"^[ \t]*from[ \t]+(jostle[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)",
                        re.MULTILINE)


def _test_index() -> dict[Path, set[str]]:
    """Test file -> the jostle definitions it imports (resolved to their defining module).

    The ``from jostle... import`` statements are read with a regular expression (test files are
    many; parsing them all would dominate the run).
    """
    tests = _ROOT / "tests"
    out: dict[Path, set[str]] = {}
    if not tests.is_dir():
        return out
    for p in sorted(tests.rglob("*.py")):
        defs: set[str] = set()
        for m in _IMPORT_RE.finditer(p.read_text(encoding="utf-8")):
            body = re.sub(r"#[^\n]*", "", m.group(2)).strip("() \t")
            for item in body.split(","):
                name = item.split(" as ")[0].strip()
                if name.isidentifier():
                    defs.add(_resolve(m.group(1), name)[0])
        out[p] = defs
    return out


def collect(modules: Sequence[str] | None = None) -> tuple[list[SectionRef], list[ClaimRef]]:
    """Sections and claims of the report, read statically from the section modules."""
    if modules is None:
        from jostle.report.sections import PROVIDERS

        modules = PROVIDERS
    tests = _test_index()
    sections: list[SectionRef] = []
    claims: dict[str, ClaimRef] = {}
    for topic in modules:
        mod = f"jostle.report.sections.{topic}"
        path = _module_file(mod)
        if path is None:
            continue
        tree = _parse(path)
        funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
        module_imports = _imports([n for n in tree.body if isinstance(n, ast.ImportFrom)], mod)
        table: dict[str, dict[str, str]] = {}
        for node in tree.body:
            value = node.value if isinstance(node, (ast.Assign, ast.AnnAssign)) else None
            targets = (node.targets if isinstance(node, ast.Assign) else
                       [node.target] if isinstance(node, ast.AnnAssign) else [])
            if isinstance(value, ast.Dict) and any(isinstance(t, ast.Name) and t.id == "CLAIMS"
                                                   for t in targets):
                for k, v in zip(value.keys, value.values):
                    if isinstance(k, ast.Constant) and isinstance(v, ast.Call):
                        table[str(k.value)] = _claim_fields(v)

        for fname, fnode in funcs.items():
            calls = sorted((n for n in ast.walk(fnode) if isinstance(n, ast.Call)
                            and _call_name(n) == "Section"
                            and not any(kw.arg == "error" for kw in n.keywords)),
                           key=lambda n: n.lineno)
            if not calls:
                continue
            helpers = [funcs[f] for f in sorted(_closure(funcs, fname, set()) - {fname})]
            imports = {**module_imports, **_imports([fnode, *helpers], mod)}
            consts = _local_consts(fnode)
            qual = f"{topic}.{fname}"
            # a builder making several sections: each Section(...) call owns what lies between
            # the previous call's end and its own end; helpers' contents go to every section
            bounds = [0] + [c.end_lineno or c.lineno for c in calls]
            bounds[-1] = 10**9
            for i, c in enumerate(calls):
                lo, hi = bounds[i], bounds[i + 1]

                def mine(n: ast.AST, lo: int = lo, hi: int = hi) -> bool:
                    ln = getattr(n, "lineno", None)
                    return ln is None or lo < ln <= hi

                nodes = [n for n in ast.walk(fnode) if mine(n)]
                for h in helpers:
                    nodes.extend(ast.walk(h))
                keys: set[str] = set()
                for n in nodes:
                    f: dict[str, str] | None = None
                    if isinstance(n, ast.Subscript) and isinstance(n.value, ast.Name) \
                            and n.value.id == "CLAIMS" and isinstance(n.slice, ast.Constant):
                        f = table.get(str(n.slice.value))
                    elif isinstance(n, ast.Call) and _call_name(n) == "Claim":
                        f = _claim_fields(n, consts)
                    if f and f.get("key"):
                        keys.add(f["key"])
                        claims.setdefault(f["key"], ClaimRef(
                            key=f["key"], where=f.get("where", ""), text=f.get("text", ""),
                            value=f.get("value", ""), module=mod)).builders.add(qual)
                used = {n.id for n in nodes if isinstance(n, ast.Name)}
                names = {(local, src, name) for local, (src, name) in imports.items()
                         if local in used and not src.startswith(_EXCLUDED_PREFIXES)
                         and name[0] != "_"}
                code = {_resolve(src, name) for _, src, name in names}
                refs = thesis_refs(n.value for n in nodes
                                   if isinstance(n, ast.Constant) and isinstance(n.value, str))
                refs |= thesis_refs(claims[k].where for k in keys)
                found: set[str] = set()
                found.update(tp.relative_to(_ROOT).as_posix() for tp, defs in tests.items()
                             if mod in defs)  # the section's own tests import its module
                for dotted, _file in code:
                    users = [tp for tp, defs in tests.items() if dotted in defs]
                    if len(users) <= _MAX_TEST_FILES:
                        found.update(tp.relative_to(_ROOT).as_posix() for tp in users)
                kw = {k.arg: k.value for k in c.keywords}
                sections.append(SectionRef(
                    id=_const(kw.get("id")), title=_const(kw.get("title")), module=mod,
                    builder=fname, claims=keys, thesis=refs, code=code, tests=found))
    return sections, sorted(claims.values(), key=lambda c: c.key)


def _ref_key(ref: str) -> tuple[int, tuple[int, ...], str]:
    kind = {"ch.": 0, "§": 1, "figure": 2}
    head = "§" if ref.startswith("§") else ref.split()[0]
    nums = tuple(int(x) for x in re.findall(r"\d+", ref))
    return kind.get(head, 3), nums, ref


def _cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def render(sections: Sequence[SectionRef] | None = None,
           claims: Sequence[ClaimRef] | None = None) -> str:
    """The map as Markdown (deterministic: sorted, paths relative to the repository)."""
    if sections is None or claims is None:
        sections, claims = collect()
    by_id: dict[str, SectionRef] = {}
    for s in sections:
        by_id.setdefault(s.id, s)
    claim_sections: dict[str, list[str]] = {}
    for s in sections:
        for k in s.claims:
            claim_sections.setdefault(k, []).append(s.id)
    lines = [
        "# Thesis map: thesis section or figure -> code -> report section -> tests",
        "",
        "Generated by `python -m jostle.report.thesis_map` from the report's claims and section",
        "builders (`src/jostle/report/sections/`); do not edit by hand.",
        "`tests/report/test_thesis_map.py` fails when this file is stale.",
        "",
        "- **Thesis** places are those the section's claims and strings cite (`§` sections,",
        "  figures, chapters); `thesis-ch1.txt Lx-y` are line numbers in the chapter-1 text.",
        "- **Code** is what the section's builder imports from jostle (plotting and the report",
        "  framework left out), with the file that defines it.",
        "- **Tests** are the section's own tests (those importing its module) and the test",
        "  files importing one of those definitions (a definition imported by more than "
        f"{_MAX_TEST_FILES} test files",
        "  is infrastructure and attributes no tests).",
        "",
        "## By thesis place",
        "",
        "| thesis | report sections | claims |",
        "|---|---|---|",
    ]
    refs: dict[str, set[str]] = {}
    for s in sections:
        for r in s.thesis:
            refs.setdefault(r, set()).add(s.id)
    ref_claims: dict[str, set[str]] = {}
    for c in claims:
        for r in thesis_refs([c.where]):
            ref_claims.setdefault(r, set()).add(c.key)
    for r in sorted(refs, key=_ref_key):
        lines.append(f"| {_cell(r)} | {', '.join(f'`{x}`' for x in sorted(refs[r]))} | "
                     f"{', '.join(f'`{x}`' for x in sorted(ref_claims.get(r, ())))} |")
    lines += ["", "## By claim", "",
              "| claim | where in the thesis | stated | report section | builder |",
              "|---|---|---|---|---|"]
    for c in claims:
        secs = sorted(set(claim_sections.get(c.key, [])))
        builder = ", ".join(f"`{b}`" for b in sorted(c.builders))
        lines.append(f"| `{_cell(c.key)}` | {_cell(c.where)} | {_cell(c.value) or '-'} | "
                     f"{', '.join(f'`{x}`' for x in secs)} | {builder} |")
    lines += ["", "## By report section", ""]
    for sid in sorted(by_id):
        s = by_id[sid]
        mfile = _module_file(s.module)
        rel = mfile.relative_to(_ROOT).as_posix() if mfile else ""
        lines += [f"### `{_cell(sid)}`: {_cell(s.title)}", "",
                  f"- builder: `{s.builder}` in `{rel}`",
                  f"- thesis: {', '.join(sorted(s.thesis, key=_ref_key)) or '-'}",
                  f"- claims: {', '.join(f'`{k}`' for k in sorted(s.claims)) or '-'}"]
        code = sorted(s.code)
        lines.append("- code: " + (", ".join(f"`{n.removeprefix('jostle.')}` ({f})" if f
                                             else f"`{n}`" for n, f in code) or "-"))
        lines.append("- tests: " + (", ".join(f"`{t}`" for t in sorted(s.tests)) or "-"))
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m jostle.report.thesis_map [--check] [--out FILE]``; returns an exit status."""
    p = argparse.ArgumentParser(prog="python -m jostle.report.thesis_map",
                                description="Write (or check) docs/thesis-map.md.")
    p.add_argument("--out", default=str(_DEFAULT_OUT), metavar="FILE")
    p.add_argument("--check", action="store_true",
                   help="exit 3 when FILE differs from what would be generated")
    args = p.parse_args(argv)
    text = render()
    out = Path(args.out)
    if args.check:
        if not out.is_file() or out.read_text(encoding="utf-8") != text:
            print(f"{out} is stale: run python -m jostle.report.thesis_map", file=sys.stderr)
            return 3
        return 0
    from jostle._atomic import atomic_write_text

    atomic_write_text(out, text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
