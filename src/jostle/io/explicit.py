"""Read the models users already have: Storm's DRN format and PRISM's explicit files (issue 11).

Two readers, one result:

* :func:`read_drn` reads Storm's explicit DRN format (``@type: DTMC`` or ``MDP``, ``@value_type:
  double`` or ``rational``), the format ``storm --exportbuild`` and ``stormpy.io.export_to_drn``
  write;
* :func:`read_prism` reads PRISM's explicit export (``prism -exportmodel``): the transitions
  ``.tra`` (``N T`` for a DTMC, ``N C T`` for an MDP, then ``s [c] t p [action]`` lines), the labels
  ``.lab`` (``0="init" 1="deadlock" ...`` then ``s: i j``), optional state rewards ``.srew``,
  transition rewards ``.trew`` and state valuations ``.sta`` (used as state names).  Storm's own
  explicit variant (a ``dtmc``/``mdp`` hint line, ``#DECLARATION`` label files) is read too.

Both return an :class:`ExplicitModel`: a jostle :class:`~jostle.model.task.Task` whose goal is the
union of the states carrying the ``goal`` labels and whose start knowledge state is the ``init``
label, with every label and reward structure of the file kept beside it.

Mapping of the file's nondeterministic choices (``choices=``):

``"adversary"`` (default)
    The robot has one action, ``go``; the file's choices at a state are the rows the adversary
    picks from.  Then ``expected_steps(adversary="worst")`` is Storm's ``Rmax=? [F goal]`` with unit
    state rewards, ``adversary="best"`` is ``Rmin``, and ``reach_probability`` is ``Pmin``.
``"actions"``
    Each file choice is a robot action with a single row, named by its choice label (``label#k``
    when a label repeats at a state, the k-th such choice in file order).  The optimal planner
    (``jostle plan --strategy optimal``) then computes ``Rmin``.

Rewards are read and kept (``state_rewards``, ``choice_rewards``; PRISM transition rewards are
folded into choice rewards as ``sum_t P(t) r(t)``, which leaves every expected total reward
unchanged) but jostle's analysis counts steps: a reward structure matters to it only when it is a
unit one (see :meth:`ExplicitModel.is_unit_reward`).

Streaming: the transition block is parsed in chunks of a few megabytes with numpy (one
``np.fromstring`` per chunk on the transition lines, gathered by a byte mask), the output arrays
are sized before they are allocated (from the header counts, or an upper bound from a counting
pass), and only the state and choice lines go through Python.  Malformed files raise a one-line
:class:`~jostle.errors.ModelValidationError` naming the file, the line and what was expected.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from jostle._validate import check_choice
from jostle.errors import ModelValidationError
from jostle.model.sparse import STAY_ACTION, SparseModel
from jostle.model.task import Task

__all__ = ["CHOICES", "MODEL_SUFFIXES", "ExplicitModel", "is_model_file", "load_model",
           "read_drn", "read_prism"]

#: How the file's nondeterministic choices are mapped (see the module docstring).
CHOICES = ("adversary", "actions")
#: File suffixes read by :func:`load_model`.
MODEL_SUFFIXES = (".drn", ".tra")
#: Name of the robot's single action under ``choices="adversary"``.
ADVERSARY_ACTION = "go"

_CHUNK = 1 << 23  # bytes per parsing chunk (8 MiB)
_EXACT_LIMIT = 200_000  # keep exact rational probabilities up to this many transitions
_NOLABEL = "__NOLABEL__"


# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ExplicitModel:
    """A model read from an explicit file, as a jostle task plus the file's labels and rewards.

    Attributes
    ----------
    task : Task
        Goal = the states with any of the goal labels; start = the ``init`` label.
    path : str
        The file read (the ``.drn`` or ``.tra``).
    model_type : {"DTMC", "MDP"}
    choices : {"adversary", "actions"}
        How the file's choices were mapped.
    goal_labels : tuple of str
    labels : dict of str to ndarray of bool, shape (n_states,)
        Every state label of the file.
    state_rewards : dict of str to ndarray of float64, shape (n_states,)
    choice_rewards : dict of str to ndarray of float64, shape (n_choices,)
        Per file choice, in file order (transition rewards folded in).
    choice_labels : tuple of str
        Per file choice, in file order (``"__NOLABEL__"`` where the file gives none).
    choice_state : ndarray of int64, shape (n_choices,)
        The state of each file choice.
    choice_row : ndarray of int64, shape (n_choices,)
        The row of ``task.model`` holding each file choice (under ``"actions"`` also its pair).
    value_type : {"double", "rational"}
    """

    task: Task
    path: str
    model_type: str
    choices: str
    goal_labels: tuple[str, ...]
    labels: Mapping[str, np.ndarray] = field(repr=False)
    state_rewards: Mapping[str, np.ndarray] = field(repr=False)
    choice_rewards: Mapping[str, np.ndarray] = field(repr=False)
    choice_labels: tuple[str, ...] = field(repr=False)
    choice_state: np.ndarray = field(repr=False)
    choice_row: np.ndarray = field(repr=False)
    value_type: str = "double"

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.task.n_states

    @property
    def n_choices(self) -> int:
        """Number of choices in the file (dead ends, which have none, not counted)."""
        return len(self.choice_state)

    @property
    def n_transitions(self) -> int:
        """Number of stored transitions of the file's choices."""
        return int(self.task.model.nnz - int(self.task.model.implicit_stay.sum()))

    @property
    def reward_names(self) -> tuple[str, ...]:
        """Names of the reward structures (state and choice parts together)."""
        return tuple(dict.fromkeys([*self.state_rewards, *self.choice_rewards]))

    def is_unit_reward(self, name: str) -> bool:
        """True when reward structure ``name`` gives every non-goal state reward 1 in total.

        That is: state reward plus choice reward equals 1 for every choice of every non-goal state,
        so its expected total reward to the goal is the expected number of steps jostle computes.
        """
        if name not in self.reward_names:
            raise ModelValidationError(
                f"reward structure {name!r} not in {self.path!r}; expected one of "
                f"{list(self.reward_names)}")
        n = self.n_states
        sr = self.state_rewards.get(name, np.zeros(n))
        cr = self.choice_rewards.get(name, np.zeros(self.n_choices))
        tot = sr[self.choice_state] + cr
        keep = ~self.task.goal[self.choice_state]
        return bool(np.all(tot[keep] == 1.0))

    def __repr__(self) -> str:
        try:
            return (f"ExplicitModel({Path(self.path).name!r}, {self.model_type}, "
                    f"n_states={self.n_states}, n_choices={self.n_choices}, "
                    f"choices={self.choices!r}, goal={list(self.goal_labels)})")
        except Exception:
            return "ExplicitModel(<invalid>)"


def is_model_file(path: str | Path) -> bool:
    """True when ``path`` names a DRN or PRISM-explicit model file (by its suffix)."""
    return Path(path).suffix.lower() in MODEL_SUFFIXES


def load_model(path: str | Path, *, goal: str | Sequence[str], choices: str = "adversary",
               atol: float = 1e-9) -> ExplicitModel:
    """Read a ``.drn`` file (:func:`read_drn`) or a PRISM ``.tra`` set (:func:`read_prism`).

    Parameters
    ----------
    path : str or Path
        The ``.drn`` file, or the ``.tra`` file of a PRISM export (its ``.lab``, ``.srew``,
        ``.trew`` and ``.sta`` siblings are found by name).
    goal : str or sequence of str
        Label(s) of the goal states (their union).
    choices : {"adversary", "actions"}
        The file's choices as the adversary's rows or as robot actions.
    atol : float
        Row-sum tolerance (rows are renormalised after the check).

    Returns
    -------
    ExplicitModel

    Raises
    ------
    ModelValidationError
        On a malformed file (naming the line), an unknown goal label, or no ``init`` state.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".drn":
        return read_drn(p, goal=goal, choices=choices, atol=atol)
    if suffix == ".tra":
        return read_prism(p, goal=goal, choices=choices, atol=atol)
    raise ModelValidationError(
        f"model file {str(p)!r}: expected a name ending in {' or '.join(MODEL_SUFFIXES)}")


# ------------------------------------------------------------------------------------------------
@dataclass
class _Parsed:
    """What both readers produce before the task is built."""

    path: str
    model_type: str
    value_type: str
    n_states: int
    choice_state: np.ndarray  # int64 per choice, non-decreasing
    choice_line: np.ndarray  # int64 per choice: line number naming it in errors
    ent_choice: np.ndarray  # per entry, non-decreasing
    ent_target: np.ndarray
    ent_prob: np.ndarray
    labels: dict[str, np.ndarray]
    state_rewards: dict[str, np.ndarray]
    choice_rewards: dict[str, np.ndarray]
    choice_labels: np.ndarray  # str or bytes per choice
    prob_exact: list[Fraction] | None = None
    state_names: tuple[str, ...] | None = None


def _err(path: str | Path, line: int | None, msg: str) -> ModelValidationError:
    where = f"{path}:{line}" if line is not None else f"{path}"
    return ModelValidationError(f"{where}: {msg}")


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


def _chunks(fh: Any, first_line: int) -> Iterator[tuple[bytes, int]]:
    """Yield (chunk ending at a newline, number of its first line) from a binary file."""
    rest = b""
    line = first_line
    while True:
        block = fh.read(_CHUNK)
        if not block:
            if rest:
                yield rest + b"\n", line
            return
        data = rest + block
        cut = data.rfind(b"\n")
        if cut < 0:
            rest = data
            continue
        chunk, rest = data[:cut + 1], data[cut + 1:]
        yield chunk, line
        line += chunk.count(b"\n")


def _parse_numbers(text: bytes) -> np.ndarray | None:
    """Whitespace-separated numbers of ``text`` as float64, or None when one does not parse."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return np.fromstring(text, dtype=np.float64, sep=" ")
        except (ValueError, DeprecationWarning):
            return None


_LABEL_RE = re.compile(r'"([^"]+)"|(\S+)')


def _split_labels(text: str) -> list[str]:
    if '"' not in text:
        return text.split()
    return [a or b for a, b in _LABEL_RE.findall(text)]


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
    try:
        fh = path.open("rb")
    except OSError as e:
        raise ModelValidationError(f"model file {str(path)!r}: cannot be read ({e.strerror})") from None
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
        for chunk, first in _chunks(fh, lineno + 1):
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
        return path.read_bytes()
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
    for chunk, first in _chunks(fh, 2):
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
    try:
        fh = path.open("rb")
    except OSError as e:
        raise ModelValidationError(f"model file {str(path)!r}: cannot be read ({e.strerror})") from None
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


# ------------------------------------------------------------------------------------------------
def _segment_gather(order: np.ndarray, starts: np.ndarray, lens: np.ndarray) -> np.ndarray:
    """Indices of the entries of segments ``order`` (each ``starts[i]:starts[i]+lens[i]``)."""
    L = lens[order]
    new_starts = np.cumsum(L) - L
    return np.arange(int(L.sum()), dtype=np.int64) + np.repeat(starts[order] - new_starts, L)


def _action_alphabet(p: _Parsed) -> tuple[np.ndarray, tuple[str, ...]]:
    """Action id per file choice and the names: the label, ``label#k`` where it repeats."""
    uniq, lab_id = np.unique(_label_strings(p.choice_labels), return_inverse=True)
    n_l = len(uniq)
    key = p.choice_state * n_l + lab_id
    order = np.argsort(key, kind="stable")
    ks = key[order]
    newg = np.ones(len(ks), dtype=bool)
    newg[1:] = ks[1:] != ks[:-1]
    gstart = np.maximum.accumulate(np.where(newg, np.arange(len(ks)), 0))
    occ_sorted = np.arange(len(ks)) - gstart
    gsize = np.diff(np.append(np.flatnonzero(newg), len(ks)))
    dup_sorted = np.repeat(gsize > 1, gsize)
    occ = np.empty(len(ks), dtype=np.int64)
    occ[order] = occ_sorted
    dup = np.empty(len(ks), dtype=bool)
    dup[order] = dup_sorted
    names = np.where(dup, np.char.add(np.char.add(uniq[lab_id].astype(str), "#"),
                                      occ.astype(str)), uniq[lab_id].astype(str))
    alpha, act = np.unique(names, return_inverse=True)
    return act.astype(np.int64), tuple(str(x) for x in alpha)


def _build(p: _Parsed, *, goal: str | Sequence[str], choices: str, atol: float) -> ExplicitModel:
    n = p.n_states
    path = p.path
    goals = (goal,) if isinstance(goal, str) else tuple(goal)
    if not goals:
        raise ModelValidationError(f"{path}: no goal label given; labels in the file: "
                                   f"{sorted(p.labels)}")
    gmask = np.zeros(n, dtype=bool)
    for g in goals:
        if g not in p.labels:
            raise ModelValidationError(f"{path}: goal label {g!r} not in the file; expected one "
                                       f"of {sorted(p.labels)}")
        gmask |= p.labels[g]
    if not gmask.any():
        raise ModelValidationError(f"{path}: goal label(s) {list(goals)} mark no state")
    if "init" not in p.labels or not p.labels["init"].any():
        raise ModelValidationError(f"{path}: no state labelled 'init'; expected the initial "
                                   "state(s) under the label 'init'")
    n_ch = len(p.choice_state)
    nnz = len(p.ent_target)
    ec = p.ent_choice.astype(np.int64)
    et = p.ent_target.astype(np.int64)
    prob = p.ent_prob
    exact = p.prob_exact
    # drop explicit zeros; check ranges per entry
    if (prob == 0).any():
        keep = prob != 0
        ec, et, prob = ec[keep], et[keep], prob[keep]
        if exact is not None:
            exact = [x for x, k in zip(exact, keep.tolist()) if k]
        nnz = len(et)
    badp = ~np.isfinite(prob) | (prob < 0) | (prob > 1 + atol)
    if badp.any():
        k = int(np.flatnonzero(badp)[0])
        c = int(ec[k])
        raise _err(path, int(p.choice_line[c]), f"probability {float(prob[k])!r} to state {int(et[k])} "
                   f"(choice of state {int(p.choice_state[c])}); expected a number in (0, 1]")
    # entries sorted by (choice, target), unique
    key = ec * n + et
    if nnz > 1:
        d = np.diff(key)
        if (d < 0).any():
            order = np.argsort(key, kind="stable")
            ec, et, prob, key = ec[order], et[order], prob[order], key[order]
            if exact is not None:
                exact = [exact[i] for i in order.tolist()]
            d = np.diff(key)
        if (d == 0).any():
            k = int(np.flatnonzero(d == 0)[0])
            c = int(ec[k])
            raise _err(path, int(p.choice_line[c]), f"state {int(p.choice_state[c])}: target "
                       f"{int(et[k])} listed twice in one choice; expected each once")
    clen = np.bincount(ec, minlength=n_ch).astype(np.int64)
    if (clen == 0).any():
        c = int(np.flatnonzero(clen == 0)[0])
        raise _err(path, int(p.choice_line[c]), f"choice of state {int(p.choice_state[c])} has "
                   "no transition; expected at least one 'TARGET : PROBABILITY'")
    sums = np.bincount(ec, weights=prob, minlength=n_ch)
    off = np.abs(sums - 1.0) > atol
    if off.any():
        c = int(np.flatnonzero(off)[0])
        raise _err(path, int(p.choice_line[c]), f"choice of state {int(p.choice_state[c])} has "
                   f"probabilities summing to {float(sums[c])!r}; expected 1 within atol={atol:g}")
    cptr = np.zeros(n_ch + 1, dtype=np.int64)
    np.cumsum(clen, out=cptr[1:])
    # row keys: (state, action); adversary: one action, actions: the alphabet
    if choices == "adversary":
        act = np.zeros(n_ch, dtype=np.int64)
        anames: tuple[str, ...] = (ADVERSARY_ACTION,)
    else:
        act, anames = _action_alphabet(p)
    has = np.zeros(n, dtype=bool)
    has[p.choice_state] = True
    dead = np.flatnonzero(~has)
    r_state = np.concatenate([p.choice_state, dead])
    r_act = np.concatenate([act, np.full(len(dead), STAY_ACTION, dtype=np.int64)])
    r_start = np.concatenate([cptr[:-1], nnz + np.arange(len(dead), dtype=np.int64)])
    r_len = np.concatenate([clen, np.ones(len(dead), dtype=np.int64)])
    et_all = np.concatenate([et, dead]) if len(dead) else et
    pr_all = np.concatenate([prob, np.ones(len(dead))]) if len(dead) else prob
    rk = r_state * (len(anames) + 1) + (r_act + 1)
    sorted_already = len(dead) == 0 and (len(rk) < 2 or bool((np.diff(rk) >= 0).all()))
    if sorted_already:
        row_order = np.arange(len(rk))
        succ, pr = et_all, pr_all
        ex_sorted = exact
    else:
        row_order = np.lexsort((np.arange(len(rk)), rk))
        gi = _segment_gather(row_order, r_start, r_len)
        succ, pr = et_all[gi], pr_all[gi]
        ex_sorted = None
        if exact is not None:
            ex_all = [*exact, *([Fraction(1)] * len(dead))]
            ex_sorted = [ex_all[i] for i in gi.tolist()]
    rk_s = rk[row_order]
    n_rows = len(rk_s)
    new_pair = np.ones(n_rows, dtype=bool)
    new_pair[1:] = rk_s[1:] != rk_s[:-1]
    if choices == "actions" and not new_pair.all():  # the alphabet makes pairs unique
        raise ModelValidationError(f"{path}: two choices of one state map to one action")
    pair_rows = np.flatnonzero(new_pair)
    pair_state = r_state[row_order][pair_rows]
    pair_action = r_act[row_order][pair_rows]
    state_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(pair_state, minlength=n), out=state_ptr[1:])
    pair_ptr = np.append(pair_rows, n_rows).astype(np.int64)
    row_ptr = np.zeros(n_rows + 1, dtype=np.int64)
    np.cumsum(r_len[row_order], out=row_ptr[1:])
    names = p.state_names if p.state_names is not None else tuple(map(str, range(n)))
    model = SparseModel(n_states=n, n_actions=len(anames), state_ptr=state_ptr,
                        pair_action=pair_action, pair_ptr=pair_ptr, row_ptr=row_ptr, succ=succ,
                        prob=pr, atol=atol, state_names=names, action_names=anames)
    inv = np.empty(n_rows, dtype=np.int64)
    inv[row_order] = np.arange(n_rows)
    prob_exact = None
    if ex_sorted is not None:
        ok = all(sum(ex_sorted[int(row_ptr[r]):int(row_ptr[r + 1])], Fraction(0)) == 1
                 for r in range(n_rows))
        prob_exact = tuple(ex_sorted) if ok else None
    task = Task(Path(path).stem, model, gmask, p.labels["init"], prob_exact=prob_exact)
    ro = {k: _frozen(v) for k, v in p.labels.items()}
    return ExplicitModel(task, path, p.model_type, choices, goals, ro,
                         {k: _frozen(v) for k, v in p.state_rewards.items()},
                         {k: _frozen(v) for k, v in p.choice_rewards.items()},
                         tuple(_label_strings(p.choice_labels).tolist()),
                         _frozen(p.choice_state), _frozen(inv[:n_ch]), p.value_type)


def _label_strings(labels: np.ndarray) -> np.ndarray:
    """Choice labels as a str array (DRN labels are read as bytes)."""
    arr = np.asarray(labels)
    if arr.dtype.kind == "S":
        try:
            return arr.astype(str)  # ASCII, the common case: fast
        except UnicodeDecodeError:
            return np.char.decode(arr, "utf-8", "replace")
    return arr.astype(str)


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.array(a, copy=True)
    out.setflags(write=False)
    return out
