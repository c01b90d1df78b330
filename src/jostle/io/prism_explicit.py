"""Read PRISM's explicit model files (issue 11): :func:`read_prism`.

The transitions ``.tra`` (``N T`` for a DTMC, ``N C T`` for an MDP, then ``s [c] t p [action]``
lines), the labels ``.lab`` (``0="init" 1="deadlock" ...`` then ``s: i j``), optional state
rewards ``.srew``, transition rewards ``.trew`` and state valuations ``.sta`` (used as state
names), as ``prism -exportmodel`` writes them; Storm's own explicit variant (a ``dtmc``/``mdp``
hint line, ``#DECLARATION`` label files) is read too.  The result, and how the file's choices are
mapped, are described in :mod:`jostle.io.explicit`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from jostle._validate import check_choice
from jostle.errors import ModelValidationError
from jostle.io._explicit_model import (
    _CHUNK,
    _NOLABEL,
    CHOICES,
    ExplicitModel,
    _build,
    _chunks,
    _err,
    _open_model,
    _parse_numbers,
    _Parsed,
)

__all__ = ["read_prism"]


# ------------------------------------------------------------------------------------------------
def read_prism(path: str | Path, *, goal: str | Sequence[str], choices: str = "adversary",
               atol: float = 1e-9) -> ExplicitModel:
    """Read PRISM's explicit model files (``.tra`` with ``.lab``, ``.srew``, ``.trew``, ``.sta``).

    Parameters
    ----------
    path : str or Path
        The ``.tra`` file; ``STEM.lab`` is required (labels, ``init``), ``STEM*.srew`` and
        ``STEM*.trew`` (reward structures) and ``STEM.sta`` (state names) are read when present.
    goal : str or sequence of str
    choices : {"adversary", "actions"}
    atol : float

    Returns
    -------
    ExplicitModel

    Raises
    ------
    ModelValidationError
        On a malformed file (naming file and line).

    Notes
    -----
    ``.tra``: header ``N T`` (DTMC) or ``N C T`` (MDP), then ``s t p [action]`` or
    ``s c t p [action]`` lines, in any order; the choice indices ``c`` of a state must be
    ``0..k-1``.  States without a choice are dead ends.  Storm's variant of the format (first line
    ``dtmc`` or ``mdp``, no counts; labels between ``#DECLARATION`` and ``#END``) is read too.
    """
    check_choice("choices", choices, CHOICES)
    return _build(_parse_prism(Path(path)), goal=goal, choices=choices, atol=atol)


def _read_text(path: Path) -> bytes:
    try:
        with _open_model(path) as fh:
            return fh.read()
    except OSError as e:
        raise ModelValidationError(f"model file {str(path)!r}: cannot be read ({e.strerror})") from None


def _numeric_table(path: Path, body: bytes, ncol: int, first_line: int,
                   *, label_col: bool) -> tuple[np.ndarray, list[str] | None]:
    """Rows of ``ncol`` numbers (optionally one trailing label) from text lines, vectorised."""
    n_lines = body.count(b"\n") + (0 if body.endswith(b"\n") or not body else 1)
    vals = _parse_numbers(body)
    if vals is not None and len(vals) == ncol * n_lines:
        return vals.reshape(-1, ncol), None
    # slow path: labels present or something malformed
    rows: list[list[float]] = []
    labs: list[str] = []
    any_label = False
    for j, raw in enumerate(body.split(b"\n")):
        toks = raw.decode("utf-8", "replace").split()
        if not toks:
            continue
        if len(toks) not in (ncol, ncol + 1) or (len(toks) == ncol + 1 and not label_col):
            raise _err(path, first_line + j, f"{len(toks)} fields; expected {ncol}"
                       + (" (or one more: an action label)" if label_col else ""))
        try:
            rows.append([float(Fraction(t)) for t in toks[:ncol]])
        except (ValueError, ZeroDivisionError):
            raise _err(path, first_line + j, f"{' '.join(toks)[:40]!r}; expected {ncol} "
                       "numbers") from None
        if len(toks) == ncol + 1:
            any_label = True
            labs.append(toks[-1])
        else:
            labs.append(_NOLABEL)
    arr = np.asarray(rows, dtype=np.float64).reshape(-1, ncol)
    return arr, (labs if any_label else None)


def _int_col(path: Path, col: np.ndarray, what: str, hi: int, first_line: int) -> np.ndarray:
    bad = (col != np.floor(col)) | (col < 0) | (col >= hi)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise _err(path, first_line + k, f"{what} {col[k]:g}; expected an integer in 0..{hi - 1}")
    return col.astype(np.int64)


def _read_tra_table(path: Path, ncol: int, n_rows: int | None, fh: Any
                    ) -> tuple[np.ndarray, list[str] | None]:
    """The transition lines of a ``.tra``, chunk by chunk into a table sized from the header."""
    table = np.empty((n_rows, ncol)) if n_rows is not None else None
    parts: list[np.ndarray] = []
    labels: list[str] | None = None
    k = 0
    for chunk, first in _chunks(fh, 2, _CHUNK):
        lines = chunk.count(b"\n")
        vals = _parse_numbers(chunk)
        if vals is not None and len(vals) == ncol * lines:
            block = vals.reshape(-1, ncol)
            labs = None
        else:
            block, labs = _numeric_table(path, chunk, ncol, first, label_col=True)
        m = len(block)
        if labs is not None and labels is None:
            labels = [_NOLABEL] * k
        if labels is not None:
            labels.extend(labs if labs is not None else [_NOLABEL] * m)
        if table is not None:
            if k + m > len(table):
                raise _err(path, first, f"more than the {len(table)} transitions the header "
                           "declares")
            table[k:k + m] = block
        else:
            parts.append(block)
        k += m
    if table is None:
        table = np.concatenate(parts) if parts else np.empty((0, ncol))
    elif k != len(table):
        raise _err(path, 1, f"header declares {len(table)} transitions; the file has {k}")
    return table, labels


def _parse_prism(path: Path) -> _Parsed:
    fh = _open_model(path)
    with fh:
        head = fh.readline().rstrip(b"\r\n")
        htoks = head.decode("utf-8", "replace").split()
        return _parse_prism_body(path, fh, head, htoks)


def _parse_prism_body(path: Path, fh: Any, head: bytes, htoks: list[str]) -> _Parsed:
    storm_hint = len(htoks) == 1 and htoks[0].lower() in ("dtmc", "mdp")
    if storm_hint:
        mdp = htoks[0].lower() == "mdp"
        n_decl = c_decl = t_decl = None
    elif len(htoks) in (2, 3) and all(t.isdigit() for t in htoks):
        mdp = len(htoks) == 3
        n_decl = int(htoks[0])
        c_decl = int(htoks[1]) if mdp else None
        t_decl = int(htoks[-1])
    else:
        raise _err(path, 1, f"header {head.decode('utf-8', 'replace')[:40]!r}; expected 'STATES "
                   "TRANSITIONS' (DTMC) or 'STATES CHOICES TRANSITIONS' (MDP)")
    ncol = 4 if mdp else 3
    table, tlabels = _read_tra_table(path, ncol, t_decl, fh)
    s_col = table[:, 0]
    hi = n_decl if n_decl is not None else int(max(s_col.max(initial=-1),
                                                   table[:, ncol - 2].max(initial=-1))) + 1
    s = _int_col(path, s_col, "state", hi, 2)
    c = _int_col(path, table[:, 1], "choice", 2**62, 2) if mdp else np.zeros(len(s), np.int64)
    t = _int_col(path, table[:, ncol - 2], "target", hi, 2)
    p = table[:, ncol - 1]
    n = hi
    if t_decl is not None and len(s) != t_decl:
        raise _err(path, 1, f"header declares {t_decl} transitions; the file has {len(s)}")
    key_c = s * (int(c.max(initial=0)) + 1) + c
    order = None
    k2 = key_c * n + t
    if len(k2) > 1 and (np.diff(k2) < 0).any():
        order = np.argsort(k2, kind="stable")
        s, c, t, p, key_c = s[order], c[order], t[order], p[order], key_c[order]
        if tlabels is not None:
            tlabels = [tlabels[i] for i in order.tolist()]
    new_choice = np.ones(len(s), dtype=bool)
    new_choice[1:] = key_c[1:] != key_c[:-1]
    cstart = np.flatnonzero(new_choice)
    choice_state = s[cstart]
    local = c[cstart]
    # local choice ids of a state must be 0..k-1
    first_of_state = np.ones(len(cstart), dtype=bool)
    first_of_state[1:] = choice_state[1:] != choice_state[:-1]
    rank = np.arange(len(cstart)) - np.maximum.accumulate(np.where(first_of_state,
                                                                   np.arange(len(cstart)), 0))
    if (local != rank).any():
        k = int(np.flatnonzero(local != rank)[0])
        line = int(order[cstart[k]] if order is not None else cstart[k]) + 2
        raise _err(path, line, f"state {int(choice_state[k])} has choice {int(local[k])} but "
                   f"not choice {int(rank[k])}; expected choice indices 0..k-1")
    if c_decl is not None and len(cstart) != c_decl:
        raise _err(path, 1, f"header declares {c_decl} choices; the file has {len(cstart)}")
    ent_choice = np.cumsum(new_choice) - 1
    entry_line = (order if order is not None else np.arange(len(s))) + 2
    choice_line = entry_line[cstart]
    choice_labels = (np.array([tlabels[i] for i in cstart.tolist()], dtype=str)
                     if tlabels is not None else np.full(len(cstart), _NOLABEL))
    parsed = _Parsed(str(path), "MDP" if mdp else "DTMC", "double", n,
                     choice_state.astype(np.int64), choice_line.astype(np.int64),
                     ent_choice, t, p, {}, {}, {}, choice_labels)
    stem = path.with_suffix("")
    parsed.labels = _read_lab(stem.with_suffix(".lab"), n)
    sta = stem.with_suffix(".sta")
    if sta.exists():
        parsed.state_names = _read_sta(sta, n)
    for f in sorted(path.parent.glob(stem.name + "*.srew")):
        name, vec = _read_srew(f, n, stem.name)
        parsed.state_rewards[name] = vec
    for f in sorted(path.parent.glob(stem.name + "*.trew")):
        name, vec = _read_trew(f, parsed, mdp, stem.name)
        parsed.choice_rewards[name] = vec
    return parsed


def _read_lab(path: Path, n: int) -> dict[str, np.ndarray]:
    if not path.exists():
        raise ModelValidationError(f"{path}: missing; expected the label file beside the .tra "
                                   "(it gives 'init' and the goal labels)")
    lines = _read_text(path).decode("utf-8", "replace").splitlines()
    names: dict[int, str] = {}
    out: dict[str, np.ndarray] = {}
    if lines and lines[0].strip() == "#DECLARATION":  # Storm's variant
        try:
            end = next(i for i, ln in enumerate(lines) if ln.strip() == "#END")
        except StopIteration:
            raise _err(path, None, "'#DECLARATION' without '#END'") from None
        decl = " ".join(lines[1:end]).split()
        for d in decl:
            out[d] = np.zeros(n, dtype=bool)
        for j in range(end + 1, len(lines)):
            toks = lines[j].split()
            if not toks:
                continue
            if not toks[0].isdigit() or int(toks[0]) >= n:
                raise _err(path, j + 1, f"state {toks[0]!r}; expected a state id in 0..{n - 1}")
            for lab in toks[1:]:
                if lab not in out:
                    raise _err(path, j + 1, f"label {lab!r} not declared in #DECLARATION")
                out[lab][int(toks[0])] = True
        return out
    if not lines:
        raise _err(path, 1, "empty; expected '0=\"init\" 1=\"deadlock\" ...' then 's: i j' lines")
    decl2: list[tuple[str, str]] = re.findall(r'(\d+)="([^"]*)"', lines[0])
    if not decl2:
        raise _err(path, 1, f"{lines[0][:40]!r}; expected label declarations such as "
                   '0="init" 1="deadlock"')
    for i, name in decl2:
        names[int(i)] = name
        out[name] = np.zeros(n, dtype=bool)
    for j in range(1, len(lines)):
        text = lines[j].strip()
        if not text:
            continue
        st, colon, rest = text.partition(":")
        if not colon or not st.strip().isdigit() or int(st) >= n:
            raise _err(path, j + 1, f"{text[:40]!r}; expected 'STATE: LABEL_INDEX ...' with a "
                       f"state in 0..{n - 1}")
        for tok in rest.split():
            if not tok.isdigit() or int(tok) not in names:
                raise _err(path, j + 1, f"label index {tok!r}; expected one of {sorted(names)}")
            out[names[int(tok)]][int(st)] = True
    return out


def _read_sta(path: Path, n: int) -> tuple[str, ...] | None:
    lines = _read_text(path).decode("utf-8", "replace").splitlines()
    names: list[str | None] = [None] * n
    for j, ln in enumerate(lines[1:], start=2):
        text = ln.strip()
        if not text:
            continue
        st, colon, val = text.partition(":")
        if not colon or not st.isdigit() or int(st) >= n:
            raise _err(path, j, f"{text[:40]!r}; expected 'STATE:(values)' with a state in "
                       f"0..{n - 1}")
        names[int(st)] = val.strip()
    if any(x is None for x in names) or len(set(names)) != n:
        return None  # incomplete or ambiguous: keep the index names
    return tuple(x for x in names if x is not None)


def _reward_name(lines: list[str], default: str) -> str:
    for ln in lines:
        m = re.match(r'#.*[Rr]eward structure\s+"?([^"]*)"?', ln.strip())
        if m and m.group(1).strip():
            return m.group(1).strip()
    return default


def _split_header(path: Path) -> tuple[list[str], list[int], bytes, int]:
    raw = _read_text(path)
    comments: list[str] = []
    pos = 0
    line = 1
    while True:
        nl = raw.find(b"\n", pos)
        cur = raw[pos:nl if nl >= 0 else len(raw)].decode("utf-8", "replace")
        if cur.strip().startswith("#") or not cur.strip():
            comments.append(cur)
            if nl < 0:
                return comments, [], b"", line
            pos, line = nl + 1, line + 1
            continue
        break
    header = [int(x) for x in cur.split()] if all(x.isdigit() for x in cur.split()) else []
    body = raw[nl + 1:] if nl >= 0 else b""
    return comments, header, body, line


def _read_srew(path: Path, n: int, stem: str) -> tuple[str, np.ndarray]:
    comments, header, body, hline = _split_header(path)
    if len(header) != 2:
        raise _err(path, hline, "expected the header 'STATES NONZEROS'")
    table, _ = _numeric_table(path, body, 2, hline + 1, label_col=False)
    st = _int_col(path, table[:, 0], "state", n, hline + 1)
    vec = np.zeros(n)
    vec[st] = table[:, 1]
    return _reward_name(comments, path.stem[len(stem):] or path.stem), vec


def _read_trew(path: Path, parsed: _Parsed, mdp: bool, stem: str) -> tuple[str, np.ndarray]:
    comments, header, body, hline = _split_header(path)
    n = parsed.n_states
    if len(header) != (3 if mdp else 2):
        raise _err(path, hline, "expected the header 'STATES CHOICES NONZEROS' (MDP) or "
                   "'STATES NONZEROS' (DTMC)")
    first = body.split(b"\n", 1)[0].split()
    ncol = len(first) if first else (4 if mdp else 3)
    table, _ = _numeric_table(path, body, ncol, hline + 1, label_col=False)
    n_ch = len(parsed.choice_state)
    # global choice id of (state, local choice)
    ptr = np.searchsorted(parsed.choice_state, np.arange(n + 1))
    st = _int_col(path, table[:, 0], "state", n, hline + 1)
    loc = (_int_col(path, table[:, 1], "choice", 2**62, hline + 1) if mdp
           else np.zeros(len(st), np.int64))
    cid = ptr[st] + loc
    bad = loc >= (ptr[st + 1] - ptr[st])
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise _err(path, hline + 1 + k, f"state {int(st[k])} has no choice {int(loc[k])}")
    out = np.zeros(n_ch)
    if ncol == (4 if mdp else 3):  # transition rewards: fold in as sum_t P(t) r(t)
        tgt = _int_col(path, table[:, -2], "target", n, hline + 1)
        keys = parsed.ent_choice.astype(np.int64) * n + parsed.ent_target
        q = cid * n + tgt
        at = np.minimum(np.searchsorted(keys, q), len(keys) - 1)
        miss = keys[at] != q
        if miss.any():
            k = int(np.flatnonzero(miss)[0])
            raise _err(path, hline + 1 + k, f"reward on transition {int(st[k])} -> "
                       f"{int(tgt[k])}, which the .tra does not have")
        np.add.at(out, cid, parsed.ent_prob[at] * table[:, -1])
    elif mdp and ncol == 3:  # choice rewards 's c r'
        np.add.at(out, cid, table[:, -1])
    else:
        raise _err(path, hline + 1, f"{ncol} fields; expected 's c t r' (MDP) or 's t r' (DTMC)")
    return _reward_name(comments, path.stem[len(stem):] or path.stem), out
