"""The result of the explicit-model readers and its builder: :class:`ExplicitModel` (issue 11).

Both readers (:mod:`jostle.io.drn`, :mod:`jostle.io.prism_explicit`) fill a :class:`_Parsed`
record; :func:`_build` checks it (probability ranges, row sums, duplicate targets, the goal and
``init`` labels) and turns it into a jostle :class:`~jostle.model.task.Task` with the file's
choices mapped to the adversary's rows or to robot actions (see :mod:`jostle.io.explicit`).  The
helpers shared by the readers (opening a file without blocking, chunked reading, vectorised number
parsing, one-line errors) are here too.
"""

from __future__ import annotations

import os
import stat
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from jostle.errors import ModelValidationError
from jostle.model.sparse import STAY_ACTION, SparseModel
from jostle.model.task import Task

__all__ = ["ADVERSARY_ACTION", "CHOICES", "MODEL_SUFFIXES", "ExplicitModel"]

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


def _file_kind(mode: int) -> str:
    return ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
            else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
            else "a socket" if stat.S_ISSOCK(mode) else "not a regular file")


def _open_model(path: Path) -> BinaryIO:
    """``path`` opened for binary reading; anything but a regular file is refused without blocking.

    A FIFO, a device (``/dev/zero``), a socket or a directory raises a one-line
    :class:`~jostle.errors.ModelValidationError`: the file is opened non-blocking and checked with
    ``fstat`` before anything is read, as :func:`jostle.io.files.read_input` does (without its size
    cap: the readers stream, sized by a counting pass).
    """
    if "\x00" in str(path):
        raise ModelValidationError(f"model file {str(path)!r}: a path cannot hold a NUL character")
    nonblock = getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, os.O_RDONLY | nonblock | getattr(os, "O_NOCTTY", 0))
    except OSError as e:
        raise ModelValidationError(f"model file {str(path)!r}: cannot be read ({e.strerror})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise ModelValidationError(f"model file {str(path)!r}: is {_file_kind(mode)}; expected "
                                       "a regular file")
        if nonblock:
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def _chunks(fh: Any, first_line: int, size: int) -> Iterator[tuple[bytes, int]]:
    """Yield (chunk ending at a newline, number of its first line) from a binary file.

    ``size`` is the number of bytes read at a time (the readers pass their ``_CHUNK``).
    """
    rest = b""
    line = first_line
    while True:
        block = fh.read(size)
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
