"""Read Storm's explicit DRN format (issue 11): :func:`read_drn`.

``@type: DTMC`` or ``MDP``, ``@value_type: double`` or ``rational``: the format
``storm --exportbuild`` and ``stormpy.io.export_to_drn`` write.  The result, and how the file's
choices are mapped, are described in :mod:`jostle.io.explicit`.

Streaming: the transition block is parsed in chunks of :data:`_CHUNK` bytes with numpy (one
``np.fromstring`` per chunk on the transition lines, gathered by a byte mask), the output arrays
are sized before they are allocated (from an upper bound given by a counting pass), and the state
and action lines are split by a vectorised fast scanner (:func:`_struct_fast`); a chunk it cannot
read falls back to the line-by-line scanner (:func:`_struct_slow`), which names the bad line.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from jostle._validate import check_choice
from jostle.io._explicit_model import (
    _CHUNK,
    _EXACT_LIMIT,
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

__all__ = ["read_drn"]


# ------------------------------------------------------------------------------------------------
def read_drn(path: str | Path, *, goal: str | Sequence[str], choices: str = "adversary",
             atol: float = 1e-9) -> ExplicitModel:
    """Read a model in Storm's DRN format.

    Parameters
    ----------
    path : str or Path
    goal : str or sequence of str
        Goal label(s).
    choices : {"adversary", "actions"}
    atol : float
        Row-sum tolerance.

    Returns
    -------
    ExplicitModel

    Raises
    ------
    ModelValidationError
        On a malformed file: the message names the file and line and what was expected.

    Notes
    -----
    Supported: ``@type`` DTMC or MDP, ``@value_type`` double or rational (exact fractions are
    kept for models up to 2e5 transitions, for ``--exact``), ``@reward_models`` with state and
    choice rewards, quoted or bare labels, ``//`` comments.  Parametric, interval and
    continuous-time models and placeholders are refused with a one-line error.

    Examples
    --------
    >>> import tempfile
    >>> text = ("@type: MDP\\n@nr_states\\n2\\n@nr_choices\\n1\\n@model\\n"
    ...         "state 0 init\\n\\taction a\\n\\t\\t1 : 1\\nstate 1 done\\n")
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "m.drn"
    ...     _ = p.write_text(text)
    ...     m = read_drn(p, goal="done")
    >>> (m.n_states, m.n_choices, bool(m.task.goal[1]))
    (2, 1, True)
    """
    check_choice("choices", choices, CHOICES)
    return _build(_parse_drn(Path(path), atol=atol), goal=goal, choices=choices, atol=atol)


def _parse_drn(path: Path, *, atol: float) -> _Parsed:
    del atol
    fh = _open_model(path)
    with fh:
        # ---- header --------------------------------------------------------------------------
        mtype = vtype = None
        n_states = n_choices_decl = None
        reward_names: list[str] = []
        lineno = 0

        def next_line() -> str:
            nonlocal lineno
            raw = fh.readline()
            if not raw:
                raise _err(path, lineno, "file ends before '@model'; expected a DRN header "
                           "(@type, @nr_states, @model)")
            lineno += 1
            return raw.decode("utf-8", "replace").rstrip("\r\n")

        def number(what: str) -> int:
            s = next_line().strip()
            if not s.isdigit():
                raise _err(path, lineno, f"{what} is {s!r}; expected a non-negative integer")
            return int(s)

        while True:
            line = next_line()
            s = line.strip()
            if not s or s.startswith("//"):
                continue
            if s.startswith("@type:"):
                mtype = s[6:].strip().upper()
                if mtype not in ("DTMC", "MDP"):
                    raise _err(path, lineno, f"@type: {s[6:].strip()}; expected DTMC or MDP "
                               "(jostle reads discrete-time models)")
            elif s.startswith("@value_type:"):
                vtype = s[12:].strip()
                if vtype not in ("double", "rational"):
                    raise _err(path, lineno, f"@value_type: {vtype}; expected double or rational")
            elif s == "@parameters":
                par = next_line().strip()
                if par:
                    raise _err(path, lineno, f"parameters {par!r}; expected a non-parametric "
                               "model (empty @parameters line)")
            elif s == "@placeholders":
                raise _err(path, lineno, "placeholders are not supported; export with "
                           "allow_placeholders=False (storm --exportbuild without --buildfull)")
            elif s == "@reward_models":
                reward_names = next_line().split()
            elif s == "@nr_states":
                n_states = number("@nr_states")
            elif s == "@nr_choices":
                n_choices_decl = number("@nr_choices")
            elif s == "@model":
                break
            else:
                raise _err(path, lineno, f"{s[:40]!r}; expected a header line (@type, "
                           "@value_type, @parameters, @reward_models, @nr_states, @nr_choices, "
                           "@model) or a // comment")
        if mtype is None:
            raise _err(path, lineno, "'@model' before '@type'; expected '@type: DTMC' or 'MDP'")
        if not n_states:
            raise _err(path, lineno, "'@model' before a positive '@nr_states'")
        body_start = fh.tell()
        # ---- sizing: a counting pass bounds the number of transitions --------------------------
        nnz_max = 0
        while True:
            block = fh.read(_CHUNK)
            if not block:
                break
            nnz_max += block.count(b":")
        fh.seek(body_start)
        n = n_states
        mdp = mtype == "MDP"
        c_cap = n_choices_decl if (mdp and n_choices_decl) else n
        idx_t = np.int32 if max(n, c_cap) < 2**31 - 1 else np.int64
        ent_choice = np.empty(nnz_max, dtype=idx_t)
        ent_target = np.empty(nnz_max, dtype=idx_t)
        ent_prob = np.empty(nnz_max, dtype=np.float64)
        exact: list[Fraction] | None = [] if vtype == "rational" and nnz_max <= _EXACT_LIMIT else None
        acc = _DrnAcc(n=n, mdp=mdp)
        nnz = 0
        for chunk, first in _chunks(fh, lineno + 1, _CHUNK):
            buf = np.frombuffer(chunk, dtype=np.uint8)
            ends = np.flatnonzero(buf == 10)
            starts = np.empty_like(ends)
            starts[0] = 0
            starts[1:] = ends[:-1] + 1
            pos = _line_kinds(buf, starts, ends)
            c0 = buf[np.minimum(pos, len(buf) - 1)]
            empty = (pos >= ends) | (c0 == 13)
            nxt = buf[np.minimum(pos + 1, len(buf) - 1)]
            comment = ~empty & (c0 == 47) & (nxt == 47)
            is_state = ~empty & (c0 == 115)  # 's'
            is_action = ~empty & (c0 == 97)  # 'a'
            is_tr = ~empty & ~comment & ~is_state & ~is_action
            opener = is_action if mdp else is_state
            carry = acc.last_kind
            n_before = acc.n_choices
            # --- state and action lines: vectorised, or line by line to name an error ------------
            if not _struct_fast(acc, buf, pos, ends, is_state, is_action, first):
                _struct_slow(acc, path, chunk, pos, ends, is_state, is_action, first)
            # --- transition lines, vectorised -------------------------------------------------
            tr = np.flatnonzero(is_tr)
            if len(tr) == 0:
                continue
            # the line opening each transition's choice must precede it (carried across chunks)
            kinds = np.where(is_state, 1, np.where(is_action, 2, 0))
            idx = np.where(kinds > 0, np.arange(len(ends)), -1)
            last = np.maximum.accumulate(idx)
            prev_kind = np.where(last >= 0, kinds[np.maximum(last, 0)], carry)
            need = 2 if mdp else 1
            badk = tr[(prev_kind[tr] == 0) | (mdp & (prev_kind[tr] != need))]
            if len(badk):
                k = int(badk[0])
                what = "'action' line" if mdp else "'state' line"
                raise _err(path, first + k, f"transition before any {what}; expected "
                           "'state ID' then " + ("'action NAME' then " if mdp else "")
                           + "'TARGET : PROBABILITY' lines")
            # choice of each line: the openers (MDP: action lines, DTMC: state lines) so far
            cum = np.cumsum(opener) - 1 + n_before
            mask8 = np.zeros(len(buf) + 1, dtype=np.int8)
            mask8[pos[tr]] += 1
            mask8[ends[tr] + 1] -= 1
            sel = buf[np.cumsum(mask8[:-1], dtype=np.int8).astype(bool)].copy()
            sel[sel == 58] = 32  # ':' -> ' '
            blob = sel.tobytes()
            m = len(tr)
            if nnz + m > nnz_max:
                _slow_transitions(path, chunk, pos, ends, tr, first)  # names a malformed line
                raise _err(path, first + int(tr[0]), "more transitions than ':' separators; "
                           "expected 'TARGET : PROBABILITY'")
            nums = None if (b"/" in blob or exact is not None) else _parse_numbers(blob)
            del sel
            if nums is not None and len(nums) == 2 * m:
                tgt = nums[0::2]
                prb = nums[1::2]
            else:
                tgt, prb, ex = _slow_transitions(path, chunk, pos, ends, tr, first)
                if exact is not None:
                    exact.extend(ex)
            bad = (tgt != np.floor(tgt)) | (tgt < 0) | (tgt >= n)
            if bad.any():
                k = int(tr[int(np.flatnonzero(bad)[0])])
                raise _err(path, first + k, f"target {tgt[bad][0]:g}; expected a state id in "
                           f"0..{n - 1}")
            ent_target[nnz:nnz + m] = tgt
            ent_prob[nnz:nnz + m] = prb
            ent_choice[nnz:nnz + m] = cum[tr]
            nnz += m
        if acc.state + 1 != n:
            raise _err(path, None, f"{acc.state + 1} states; expected @nr_states={n}")
        n_ch = acc.n_choices
        if mdp and n_choices_decl and n_ch != n_choices_decl:
            raise _err(path, None, f"{n_ch} choices; expected @nr_choices={n_choices_decl}")
        st_rew = _reward_vectors(acc.srew, n, reward_names)
        ch_rew = _reward_vectors(acc.crew, n_ch, reward_names)
        for rname in reward_names:  # declared but all zero
            if rname not in st_rew and rname not in ch_rew:
                st_rew[rname] = np.zeros(n)
        lab_masks: dict[str, np.ndarray] = {}
        for lname, parts in acc.labels.items():
            mask = np.zeros(n, dtype=bool)
            mask[np.concatenate(parts)] = True
            lab_masks[lname] = mask
        clabels = (np.concatenate(acc.choice_label) if acc.choice_label
                   else np.empty(0, dtype="S1"))
        return _Parsed(str(path), mtype, vtype or "double", n,
                       _cat(acc.choice_state), _cat(acc.choice_line),
                       ent_choice[:nnz], ent_target[:nnz], ent_prob[:nnz], lab_masks, st_rew,
                       ch_rew, clabels,
                       exact if exact is not None and len(exact) == nnz else None)


def _line_kinds(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """First non-blank position of each line (tabs and spaces skipped), vectorised."""
    pos = starts.copy()
    for _ in range(64):
        live = pos < ends
        if not live.any():
            break
        c = buf[np.where(live, pos, 0)]
        ws = live & ((c == 32) | (c == 9))
        if not ws.any():
            break
        pos[ws] += 1
    return pos


_LABEL_RE = re.compile(r'"([^"]+)"|(\S+)')


def _split_labels(text: str) -> list[str]:
    if '"' not in text:
        return text.split()
    return [a or b for a, b in _LABEL_RE.findall(text)]


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts).astype(np.int64) if parts else np.empty(0, dtype=np.int64)


@dataclass
class _DrnAcc:
    """What the DRN reader has gathered so far (carried from chunk to chunk)."""

    n: int
    mdp: bool
    state: int = -1
    n_choices: int = 0
    last_kind: int = 0  # kind of the last state/action line: 0 none, 1 state, 2 action
    dtmc_action_done: bool = False  # DTMC: the current state already had its action line
    choice_state: list[np.ndarray] = field(default_factory=list)
    choice_line: list[np.ndarray] = field(default_factory=list)
    choice_label: list[np.ndarray] = field(default_factory=list)
    srew: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    crew: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    labels: dict[str, list[np.ndarray]] = field(default_factory=dict)


def _gather(buf: np.ndarray, a: np.ndarray, b: np.ndarray, sep: int) -> np.ndarray:
    """The bytes of regions ``a[i]:b[i]`` (disjoint, increasing), each followed by ``sep``.

    The byte at ``b[i]`` (which must exist) is taken along and overwritten by ``sep``.
    """
    if len(a) == 0:
        return np.empty(0, dtype=np.uint8)
    mark = np.zeros(len(buf) + 1, dtype=np.int8)
    mark[a] += 1
    mark[b + 1] -= 1
    out = buf[np.cumsum(mark[:-1], dtype=np.int8).astype(bool)].copy()
    out[np.cumsum(b - a + 1) - 1] = sep
    return out


def _prefix_ok(buf: np.ndarray, pos: np.ndarray, word: bytes) -> bool:
    last = len(buf) - 1
    ok = np.ones(len(pos), dtype=bool)
    for j, ch in enumerate(word):
        ok &= buf[np.minimum(pos + j, last)] == ch
    return bool(ok.all())


def _fields(buf: np.ndarray, pos: np.ndarray, ends: np.ndarray, skip: int, delim: np.ndarray,
            close: np.ndarray, comma_cum: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Split ``WORD TOKEN [r1, r2] rest``: token range, reward range and count, rest start.

    Returns None when a line does not have that shape (the slow path then names the error).
    """
    a = pos + skip
    e = delim[np.searchsorted(delim, a)]
    if (e <= a).any():
        return None
    has_r = (e < ends) & (buf[np.minimum(e + 1, len(buf) - 1)] == 91)  # '['
    ra = e + 2
    rb = close[np.minimum(np.searchsorted(close, ra), len(close) - 1)] if len(close) else ra
    if (has_r & ((rb >= ends) | (rb < ra))).any():
        return None
    top = len(buf)
    cnt = np.where(has_r, comma_cum[np.minimum(rb, top)] - comma_cum[np.minimum(ra, top)] + 1, 0)
    rest = np.where(has_r, rb + 1, np.minimum(e + 1, ends))
    return a, e, np.where(has_r, ra, -1), np.where(has_r, rb, -1), np.stack([cnt, rest])


def _struct_fast(acc: _DrnAcc, buf: np.ndarray, pos: np.ndarray, ends: np.ndarray,
                 is_state: np.ndarray, is_action: np.ndarray, first: int) -> bool:
    """State and action lines of one chunk, vectorised; False to fall back to the slow path."""
    st = np.flatnonzero(is_state)
    ac = np.flatnonzero(is_action)
    if not (_prefix_ok(buf, pos[st], b"state ") and _prefix_ok(buf, pos[ac], b"action ")):
        return False
    delim = np.flatnonzero((buf == 32) | (buf == 10) | (buf == 13) | (buf == 9))
    close = np.flatnonzero(buf == 93)
    comma_cum = np.zeros(len(buf) + 1, dtype=np.int32)
    np.cumsum(buf == 44, dtype=np.int32, out=comma_cum[1:])
    # ---- states ----------------------------------------------------------------------------
    fs = _fields(buf, pos[st], ends[st], 6, delim, close, comma_cum)
    if fs is None:
        return False
    a, e, ra, rb, cr = fs
    ids = _parse_numbers(_gather(buf, a, e, 32).tobytes()) if len(st) else np.empty(0)
    expect = np.arange(acc.state + 1, acc.state + 1 + len(st))
    if ids is None or len(ids) != len(st) or (ids != expect).any() or (expect >= acc.n).any():
        return False
    rest = cr[1]
    lead = buf[np.minimum(rest, len(buf) - 1)]
    if (((lead == 33) | (lead == 123)) & (rest < ends[st])).any():  # '!' rate, '{' observation
        return False
    srew = _rewards_fast(buf, ra, rb, cr[0])
    if isinstance(srew, bool):
        return False
    # ---- actions ---------------------------------------------------------------------------
    fa = _fields(buf, pos[ac], ends[ac], 7, delim, close, comma_cum)
    if fa is None:
        return False
    aa, ae, ara, arb, acr = fa
    crew = _rewards_fast(buf, ara, arb, acr[0])
    if isinstance(crew, bool):
        return False
    # state of each action line (the last state line before it)
    line_state = np.cumsum(is_state) - 1 + (acc.state + 1)
    a_state = line_state[ac]
    if (a_state < 0).any():
        return False
    lab_blob = _gather(buf, aa, ae, 10).tobytes()
    a_labels = np.array(lab_blob.split(b"\n")[:-1], dtype="S") if len(ac) else np.empty(0, "S1")
    if acc.mdp:
        c_state, c_line, c_label = a_state, first + ac, a_labels
        a_choice = acc.n_choices + np.arange(len(ac))
    else:
        # DTMC: one choice per state line; at most one action line per state names it
        if len(ac) and ((np.diff(a_state) == 0).any()
                        or (acc.dtmc_action_done and a_state[0] == acc.state)):
            return False
        c_state, c_line = expect, first + st
        c_label = np.full(len(st), _NOLABEL.encode(), dtype="S")
        a_choice = a_state
        own = a_state >= acc.state + 1  # actions of this chunk's states
        if len(c_label) and own.any():
            c_label = c_label.astype(f"S{max(c_label.itemsize, a_labels.itemsize)}")
            c_label[a_state[own] - (acc.state + 1)] = a_labels[own]
        if (~own).any():  # the action line of the previous chunk's last state
            prev = acc.choice_label[-1].astype(f"S{max(acc.choice_label[-1].itemsize, a_labels.itemsize)}")
            prev[-1] = a_labels[~own][0]
            acc.choice_label[-1] = prev
    # ---- commit ----------------------------------------------------------------------------
    if srew is not None:
        acc.srew.append((expect[srew[0]], srew[1]))
    if crew is not None:
        acc.crew.append((a_choice[crew[0]], crew[1]))
    est = ends[st]
    lab_rows = np.flatnonzero(rest < est)
    if len(lab_rows):
        texts = _gather(buf, rest[lab_rows], est[lab_rows], 10).tobytes().split(b"\n")
        by_label: dict[str, list[int]] = {}
        ids_l = expect[lab_rows].tolist()
        for sid, raw in zip(ids_l, texts):
            for lab in _split_labels(raw.decode("utf-8", "replace")):
                by_label.setdefault(lab, []).append(sid)
        for lab, lst in by_label.items():
            acc.labels.setdefault(lab, []).append(np.asarray(lst, dtype=np.int64))
    acc.choice_state.append(c_state)
    acc.choice_line.append(np.asarray(c_line, dtype=np.int64))
    acc.choice_label.append(c_label)
    if len(st):
        acc.state = int(expect[-1])
        acc.dtmc_action_done = False
    if not acc.mdp and len(ac) and a_state[-1] == acc.state:
        acc.dtmc_action_done = True
    acc.n_choices += len(c_state)
    kinds = np.zeros(len(ends), dtype=np.int8)
    kinds[st] = 1
    kinds[ac] = 2
    nz = np.flatnonzero(kinds)
    if len(nz):
        acc.last_kind = int(kinds[nz[-1]])
    return True


def _rewards_fast(buf: np.ndarray, ra: np.ndarray, rb: np.ndarray, cnt: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray] | bool | None:
    """Bracketed reward lists: (line index, values (k, R)); None if none; False if irregular."""
    rows = np.flatnonzero(ra >= 0)
    if len(rows) == 0:
        return None
    r = int(cnt[rows].max())
    if (cnt[rows] != r).any():
        return False
    blob = _gather(buf, ra[rows], rb[rows], 32)
    blob[blob == 44] = 32
    vals = _parse_numbers(blob.tobytes())
    if vals is None or len(vals) != r * len(rows):
        return False
    return rows, vals.reshape(-1, r)


def _struct_slow(acc: _DrnAcc, path: Path, chunk: bytes, pos: np.ndarray, ends: np.ndarray,
                 is_state: np.ndarray, is_action: np.ndarray, first: int) -> None:
    """State and action lines of one chunk, line by line (raises naming the bad line)."""
    n, mdp = acc.n, acc.mdp
    c_state: list[int] = []
    c_line: list[int] = []
    c_label: list[bytes] = []
    s_idx: list[int] = []
    s_val: list[list[float]] = []
    a_idx: list[int] = []
    a_val: list[list[float]] = []
    state = acc.state
    action_done = acc.dtmc_action_done

    def rewards(text: str, line_no: int) -> list[float]:
        try:
            return [float(x) if "/" not in x else float(Fraction(x.strip()))
                    for x in text.split(",")]
        except (ValueError, ZeroDivisionError):
            raise _err(path, line_no, f"rewards [{text}]; expected comma-separated numbers") from None

    for k in np.flatnonzero(is_state | is_action).tolist():
        ln = first + k
        text = chunk[pos[k]:ends[k]].decode("utf-8", "replace").rstrip("\r")
        if is_state[k]:
            if not text.startswith("state "):
                raise _err(path, ln, f"{text[:40]!r}; expected 'state ID [rewards] [labels]', "
                           "'action NAME [rewards]' or 'TARGET : PROBABILITY'")
            rest = text[6:].lstrip()
            sid, _, rest = rest.partition(" ")
            state += 1
            if not sid.isdigit() or int(sid) != state:
                raise _err(path, ln, f"state id {sid!r}; expected {state} (ids in order, without "
                           "gaps)")
            if state >= n:
                raise _err(path, ln, f"state {state}; expected at most @nr_states={n} states")
            rest = rest.lstrip()
            if rest.startswith("!") or rest.startswith("{"):
                raise _err(path, ln, "exit rate or observation; expected a DTMC or MDP state")
            if rest.startswith("["):
                close = rest.find("]")
                if close < 0:
                    raise _err(path, ln, "state rewards without ']'")
                s_idx.append(state)
                s_val.append(rewards(rest[1:close], ln))
                rest = rest[close + 1:]
            for lab in _split_labels(rest):
                acc.labels.setdefault(lab, []).append(np.array([state], dtype=np.int64))
            action_done = False
            if not mdp:
                c_state.append(state)
                c_line.append(ln)
                c_label.append(_NOLABEL.encode())
            acc.last_kind = 1
        else:
            if not text.startswith("action "):
                raise _err(path, ln, f"{text[:40]!r}; expected 'action NAME [rewards]'")
            if state < 0:
                raise _err(path, ln, "'action' before the first 'state' line")
            rest = text[7:].lstrip()
            name, _, rest = rest.partition(" ")
            rest = rest.lstrip()
            if mdp:
                c_state.append(state)
                c_line.append(ln)
                c_label.append((name or _NOLABEL).encode())
                cid = acc.n_choices + len(c_state) - 1
            elif action_done:
                raise _err(path, ln, "a second 'action' in a DTMC state; expected one (or "
                           "declare '@type: MDP')")
            else:
                cid = state
                if c_label:
                    c_label[-1] = (name or _NOLABEL).encode()
                elif acc.choice_label:
                    prev = acc.choice_label[-1].astype(f"S{max(acc.choice_label[-1].itemsize, len(name))}")
                    prev[-1] = name.encode()
                    acc.choice_label[-1] = prev
            action_done = True
            if rest.startswith("["):
                close = rest.find("]")
                if close < 0:
                    raise _err(path, ln, "action rewards without ']'")
                a_idx.append(cid)
                a_val.append(rewards(rest[1:close], ln))
            acc.last_kind = 2
    for idx, val, dest in ((s_idx, s_val, acc.srew), (a_idx, a_val, acc.crew)):
        if idx:
            r = max(map(len, val))
            arr = np.zeros((len(val), r))
            for j, v in enumerate(val):
                arr[j, :len(v)] = v
            dest.append((np.asarray(idx, dtype=np.int64), arr))
    acc.choice_state.append(np.asarray(c_state, dtype=np.int64))
    acc.choice_line.append(np.asarray(c_line, dtype=np.int64))
    acc.choice_label.append(np.array(c_label, dtype="S") if c_label else np.empty(0, "S1"))
    acc.state = state
    acc.dtmc_action_done = action_done
    acc.n_choices += len(c_state)


def _reward_vectors(parts: list[tuple[np.ndarray, np.ndarray]], size: int,
                    names: list[str]) -> dict[str, np.ndarray]:
    """Dense reward vectors, one per reward model, from (indices, values (k, R)) parts."""
    r = max((v.shape[1] for _, v in parts), default=0)
    out: dict[str, np.ndarray] = {}
    for j in range(r):
        vec = np.zeros(size)
        for idx, vals in parts:
            if vals.shape[1] > j:
                vec[idx] = vals[:, j]
        if vec.any():
            out[names[j] if j < len(names) else f"rew{j}"] = vec
    return out


def _slow_transitions(path: Path, chunk: bytes, pos: np.ndarray, ends: np.ndarray,
                      tr: np.ndarray, first: int
                      ) -> tuple[np.ndarray, np.ndarray, list[Fraction]]:
    """Line-by-line parse of a chunk's transitions (rational values, or to name a bad line)."""
    tgt = np.empty(len(tr))
    prb = np.empty(len(tr))
    ex: list[Fraction] = []
    for j, k in enumerate(tr.tolist()):
        text = chunk[pos[k]:ends[k]].decode("utf-8", "replace").strip()
        a, colon, b = text.partition(":")
        a, b = a.strip(), b.strip()
        if not colon or not a.isdigit() or not b:
            raise _err(path, first + k, f"{text[:40]!r}; expected 'TARGET : PROBABILITY', "
                       "'state ID ...' or 'action NAME ...'")
        try:
            f = Fraction(b)
        except (ValueError, ZeroDivisionError):
            raise _err(path, first + k, f"probability {b!r}; expected a number such as 0.5 or "
                       "1/2") from None
        tgt[j] = int(a)
        prb[j] = float(f)
        ex.append(f)
    return tgt, prb, ex
