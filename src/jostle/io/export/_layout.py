"""The explicit MDP shared by the PRISM and DRN writers: node layout, text chunks, sidecar.

:func:`_explicit` flattens an :class:`~jostle.induced.InducedModel` into the node layout described
in :mod:`jostle.io.export` (state nodes, pair nodes when ``p = 2``, an initial choice node); the
text helpers here stream that MDP in chunks of :data:`_CHUNK` nodes, and :func:`_sidecar` is the
JSON map from node indices back to our labels.  The writers are in :mod:`.prism`, :mod:`.drn` and
:mod:`.dot`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from jostle._atomic import atomic_open, json_safe
from jostle._validate import check_choice, shorten
from jostle.errors import ParameterError
from jostle.induced import InducedModel

__all__ = ["EXACT_LIMIT", "PRISM_INT_MAX", "SIDECAR_FORMAT"]

#: Largest number of MDP entries for which ``probabilities="auto"`` writes exact fractions.
EXACT_LIMIT = 200_000
#: Format tag of the JSON sidecar.
SIDECAR_FORMAT = "jostle-export-sidecar/1"

_PROBABILITY_MODES = ("auto", "exact", "float")
_CHUNK = 1 << 18  # nodes per text chunk when streaming large exports


# ------------------------------------------------------------------------------------------------
# the explicit MDP shared by the PRISM and DRN writers
@dataclass(frozen=True, eq=False)
class _Explicit:
    n_nodes: int
    choice_ptr: np.ndarray  # int64, n_nodes + 1
    entry_ptr: np.ndarray  # int64, n_choices + 1
    target: np.ndarray  # int64, nnz
    prob: np.ndarray  # float64, nnz
    prob_exact: tuple[Fraction, ...] | None
    p: int
    n_goal: int  # goal nodes are [0, n_goal)
    n_start: int  # non-goal start state nodes are [n_goal, n_goal + n_start)
    n_state_nodes: int  # state nodes are [0, n_state_nodes); non-goal ones carry the reward
    init: int
    has_init_node: bool
    state_node: np.ndarray  # node of each task state
    node_state: np.ndarray  # task state of each node (-1 for the initial choice node)
    node_pair: np.ndarray  # pair of each node (-1 unless a pair node)
    goal_start_nodes: np.ndarray  # nodes of goal states that are in K0

    @property
    def n_choices(self) -> int:
        return int(self.choice_ptr[-1])

    @property
    def nnz(self) -> int:
        return len(self.target)


def _gather(ptr: np.ndarray, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions of CSR groups ``sel`` concatenated, and the owner (index into ``sel``) of each."""
    starts = ptr[sel]
    lens = ptr[sel + 1] - starts
    total = int(lens.sum())
    owner = np.repeat(np.arange(len(sel), dtype=np.int64), lens)
    if total == 0:
        return np.empty(0, dtype=np.int64), owner
    offs = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(lens) - lens, lens)
    return np.repeat(starts, lens) + offs, owner


def _exact_available(ind: InducedModel) -> bool:
    strat = ind.strategy
    return (ind.task.prob_exact is not None and ind.model is ind.task.model
            and strat is not None and strat.table_exact is not None)


def _exact_row_probs(ind: InducedModel) -> list[Fraction]:
    """Exact entry probabilities of the model rows, renormalised per row as the floats were."""
    px = ind.task.prob_exact
    m = ind.model
    assert px is not None  # guarded by _exact_available
    out = list(px)
    rp = m.row_ptr
    for r in range(m.n_rows):
        lo, hi = int(rp[r]), int(rp[r + 1])
        tot = sum(out[lo:hi], Fraction(0))
        if tot != 1:
            out[lo:hi] = [x / tot for x in out[lo:hi]]
    return out


class _Pieces:
    """Accumulates choice groups: (node, raw entries with provenance)."""

    def __init__(self) -> None:
        self.choice_node: list[np.ndarray] = []
        self.choice_order: list[np.ndarray] = []
        self.choice_order2: list[np.ndarray] = []
        self.entry_choice: list[np.ndarray] = []
        self.target: list[np.ndarray] = []
        self.prob: list[np.ndarray] = []
        self.src_e: list[np.ndarray] = []  # model entry index or -1
        self.src_w: list[np.ndarray] = []  # W data index or -1
        self.n = 0

    def add(self, node: np.ndarray, order1: np.ndarray, order2: np.ndarray,
            entry_choice: np.ndarray, target: np.ndarray, prob: np.ndarray, src_e: np.ndarray,
            src_w: np.ndarray) -> None:
        """Add choices, ordered within a node by (order1, order2); ``entry_choice`` is local."""
        self.choice_node.append(node.astype(np.int64))
        self.choice_order.append(order1.astype(np.int64))
        self.choice_order2.append(order2.astype(np.int64))
        self.entry_choice.append(entry_choice.astype(np.int64) + self.n)
        self.target.append(target.astype(np.int64))
        self.prob.append(prob.astype(np.float64))
        self.src_e.append(src_e.astype(np.int64))
        self.src_w.append(src_w.astype(np.int64))
        self.n += len(node)


def _cat(parts: list[np.ndarray], dtype: Any) -> np.ndarray:
    return np.concatenate(parts).astype(dtype) if parts else np.empty(0, dtype=dtype)


def _explicit(ind: InducedModel, *, probabilities: str) -> _Explicit:
    """Flatten the induced model into an explicit MDP (vectorised; see the module docstring)."""
    check_choice("probabilities", probabilities, _PROBABILITY_MODES)
    m = ind.model
    n = m.n_states
    goal = np.asarray(ind.goal, dtype=bool)
    start = np.asarray(ind.start, dtype=bool)
    free = goal | np.asarray(m.implicit_stay, dtype=bool)
    exact_ok = _exact_available(ind)
    if probabilities == "exact" and not exact_ok:
        raise ParameterError(
            "probabilities='exact': the task or the strategy carries no exact probabilities "
            "(build them from a task file or dictionary); expected 'auto' or 'float'")
    use_exact = exact_ok and (probabilities == "exact"
                              or (probabilities == "auto" and m.nnz <= EXACT_LIMIT))

    # -- state nodes: goal, non-goal start, other non-goal (each by index) --
    key = np.where(goal, 0, np.where(start, 1, 2))
    order = np.lexsort((np.arange(n), key))
    state_node = np.empty(n, dtype=np.int64)
    state_node[order] = np.arange(n, dtype=np.int64)
    n_goal = int(goal.sum())
    n_start = int((start & ~goal).sum())

    W = ind.W
    sc_ptr = np.asarray(ind.sc_ptr, dtype=np.int64)
    sc_state = np.repeat(np.arange(n, dtype=np.int64), np.diff(sc_ptr))
    sc_active = ~free[sc_state]
    w_indptr = np.asarray(W.indptr, dtype=np.int64)
    w_nnz = np.diff(w_indptr)
    w_col = np.asarray(W.indices, dtype=np.int64)
    w_val = np.asarray(W.data, dtype=np.float64)
    n_rows_of_pair = np.diff(np.asarray(m.pair_ptr, dtype=np.int64))
    w_row = np.repeat(np.arange(len(w_nnz), dtype=np.int64), w_nnz)
    multi_sc = sc_active & (w_nnz > 1)
    bad = multi_sc[w_row] & (n_rows_of_pair[w_col] > 1)
    p = 2 if bool(bad.any()) else 1

    pair_ptr = np.asarray(m.pair_ptr, dtype=np.int64)
    row_ptr = np.asarray(m.row_ptr, dtype=np.int64)
    succ = np.asarray(m.succ, dtype=np.int64)
    mprob = np.asarray(m.prob, dtype=np.float64)
    pieces = _Pieces()
    act_sc = np.flatnonzero(sc_active)
    n_pair_nodes = 0
    pair_node = np.full(m.n_pairs, -1, dtype=np.int64)

    if p == 1:
        # (a) sensor choices executing one pair: one choice per row of that pair
        single = act_sc[w_nnz[act_sc] == 1]
        q = w_col[w_indptr[single]]
        rows, owner = _gather(pair_ptr, q)
        ent, eo = _gather(row_ptr, rows)
        node = state_node[sc_state[single[owner]]]
        pieces.add(node, single[owner], rows, eo, state_node[succ[ent]], mprob[ent], ent,
                   np.full(len(ent), -1))
        # (b) sensor choices mixing single-row pairs: one choice, the W-weighted mixture
        multi = act_sc[w_nnz[act_sc] > 1]
        if len(multi):
            wk, wo = _gather(w_indptr, multi)  # W data indices, owner = choice
            rows_b = pair_ptr[w_col[wk]]
            ent_b, eo_b = _gather(row_ptr, rows_b)
            ch = wo[eo_b]
            tgt = state_node[succ[ent_b]]
            raw_p = w_val[wk[eo_b]] * mprob[ent_b]
            pieces.add(state_node[sc_state[multi]], multi, np.zeros(len(multi)), ch, tgt, raw_p,
                       ent_b, wk[eo_b])
    else:
        # pair nodes: executed pairs of non-free states, by pair index
        ex = np.zeros(m.n_pairs, dtype=bool)
        ex[w_col[sc_active[w_row]]] = True
        ex_pairs = np.flatnonzero(ex)
        n_pair_nodes = len(ex_pairs)
        pair_node[ex_pairs] = n + np.arange(n_pair_nodes, dtype=np.int64)
        # state nodes: one choice per sensor choice, a distribution over pair nodes
        wk, wo = _gather(w_indptr, act_sc)
        pieces.add(state_node[sc_state[act_sc]], act_sc, np.zeros(len(act_sc)), wo,
                   pair_node[w_col[wk]], w_val[wk], np.full(len(wk), -1), wk)
        # pair nodes: one choice per row
        rows, owner = _gather(pair_ptr, ex_pairs)
        ent, eo = _gather(row_ptr, rows)
        pieces.add(pair_node[ex_pairs[owner]], rows, np.zeros(len(rows)), eo,
                   state_node[succ[ent]], mprob[ent], ent, np.full(len(ent), -1))
    # free states: absorbing self-loops
    fs = np.flatnonzero(free)
    fnode = state_node[fs]
    pieces.add(fnode, np.zeros(len(fs)), np.zeros(len(fs)), np.arange(len(fs)), fnode,
               np.ones(len(fs)), np.full(len(fs), -1), np.full(len(fs), -1))
    n_nodes = n + n_pair_nodes
    starts = np.flatnonzero(start)
    has_init = len(starts) > 1
    if has_init:
        init = n_nodes
        n_nodes += 1
        k0 = len(starts)
        pieces.add(np.full(k0, init), np.arange(k0), np.zeros(k0), np.arange(k0),
                   state_node[starts], np.ones(k0), np.full(k0, -1), np.full(k0, -1))
    else:
        init = int(state_node[starts[0]])

    # -- assemble: choices sorted by (node, order), raw entries grouped per choice --
    c_node = _cat(pieces.choice_node, np.int64)
    c_ord = _cat(pieces.choice_order, np.int64)
    c_ord2 = _cat(pieces.choice_order2, np.int64)
    e_ch = _cat(pieces.entry_choice, np.int64)
    e_t = _cat(pieces.target, np.int64)
    e_p = _cat(pieces.prob, np.float64)
    e_se = _cat(pieces.src_e, np.int64)
    e_sw = _cat(pieces.src_w, np.int64)
    corder = np.lexsort((c_ord2, c_ord, c_node))
    crank = np.empty_like(corder)
    crank[corder] = np.arange(len(corder), dtype=np.int64)
    e_ch = crank[e_ch]
    # entries sorted by (choice, target); duplicates (from mixtures) summed
    eorder = np.lexsort((e_t, e_ch))
    e_ch, e_t, e_p, e_se, e_sw = e_ch[eorder], e_t[eorder], e_p[eorder], e_se[eorder], e_sw[eorder]
    new = np.ones(len(e_ch), dtype=bool)
    new[1:] = (e_ch[1:] != e_ch[:-1]) | (e_t[1:] != e_t[:-1])
    raw_to_final = np.cumsum(new) - 1
    fin_ch = e_ch[new]
    fin_t = e_t[new]
    if new.all():
        fin_p = e_p
    else:
        fin_p = np.bincount(raw_to_final, weights=e_p, minlength=int(new.sum()))
    n_choices = len(c_node)
    entry_ptr = np.zeros(n_choices + 1, dtype=np.int64)
    np.cumsum(np.bincount(fin_ch, minlength=n_choices), out=entry_ptr[1:])
    choice_ptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(c_node, minlength=n_nodes), out=choice_ptr[1:])

    exact: tuple[Fraction, ...] | None = None
    if use_exact:
        rx = _exact_row_probs(ind)
        wx_d = ind.exact_weights()
        wx = [wx_d.get((int(j), int(c)), Fraction(0)) for j, c in zip(w_row, w_col)]
        acc = [Fraction(0)] * len(fin_t)
        for i in range(len(e_ch)):
            val = Fraction(1)
            if e_se[i] >= 0:
                val *= rx[int(e_se[i])]
            if e_sw[i] >= 0:
                val *= wx[int(e_sw[i])]
            acc[int(raw_to_final[i])] += val
        exact = tuple(acc)

    node_state = np.full(n_nodes, -1, dtype=np.int64)
    node_state[state_node] = np.arange(n, dtype=np.int64)
    node_pair = np.full(n_nodes, -1, dtype=np.int64)
    if n_pair_nodes:
        ex_pairs = np.flatnonzero(pair_node >= 0)
        node_pair[pair_node[ex_pairs]] = ex_pairs
        node_state[pair_node[ex_pairs]] = np.asarray(m.pair_state)[ex_pairs]
    goal_start_nodes = np.sort(state_node[np.flatnonzero(goal & start)])
    return _Explicit(n_nodes, choice_ptr, entry_ptr, fin_t, fin_p, exact, p, n_goal, n_start, n,
                     init, has_init, state_node, node_state, node_pair, goal_start_nodes)


# ------------------------------------------------------------------------------------------------
# text generation
def _prob_strings(ex: _Explicit, lo: int, hi: int) -> np.ndarray:
    """Probability strings of entries lo:hi (exact fractions when available)."""
    if ex.prob_exact is not None:
        return np.array([str(x) for x in ex.prob_exact[lo:hi]], dtype=object)
    vals = ex.prob[lo:hi]
    uniq, inv = np.unique(vals, return_inverse=True)
    table = np.array([repr(float(u)) for u in uniq], dtype=object)
    return table[inv]


def _int_strings(a: np.ndarray) -> np.ndarray:
    return a.astype(str).astype(object)


def _interleave(head: np.ndarray, body: np.ndarray, body_group_ptr: np.ndarray) -> str:
    """Concatenate head[i] followed by body[ptr[i]:ptr[i+1]] for every i."""
    n_head = len(head)
    out = np.empty(n_head + len(body), dtype=object)
    head_pos = np.arange(n_head, dtype=np.int64) + (body_group_ptr[:-1] - body_group_ptr[0])
    out[head_pos] = head
    mask = np.ones(len(out), dtype=bool)
    mask[head_pos] = False
    out[mask] = body
    return "".join(out.tolist())


def _node_chunks(ex: _Explicit) -> Iterator[tuple[int, int]]:
    for lo in range(0, ex.n_nodes, _CHUNK):
        yield lo, min(ex.n_nodes, lo + _CHUNK)


#: Largest step bound a property may carry: PRISM's (and Storm's) integers are 32-bit signed.
PRISM_INT_MAX = 2**31 - 1


def _bound(ex: _Explicit, k: int) -> int:
    m = ex.p * k + (1 if ex.has_init_node else 0)
    if m > PRISM_INT_MAX:
        k_max = (PRISM_INT_MAX - (1 if ex.has_init_node else 0)) // ex.p
        raise ParameterError(
            f"k={k}: the step bound m = {ex.p}*{k}{' + 1' if ex.has_init_node else ''} = {m} "
            f"exceeds PRISM's integer range (2^31-1); expected k <= {k_max}")
    return m


def _sidecar(ind: InducedModel, ex: _Explicit, k: int, fmt: str) -> dict[str, Any]:
    task = ind.task
    names = task.state_names
    acts = ind.model
    state_nodes = [names[int(s)] for s in ex.node_state[:ex.n_state_nodes]]
    pair_idx = ex.node_pair[ex.n_state_nodes:ex.n_state_nodes + int((ex.node_pair >= 0).sum())]
    pairs = [[names[int(acts.pair_state[q])], acts.action_label(int(acts.pair_action[q]))]
             for q in pair_idx]
    n_pairs = len(pairs)
    return {
        "format": SIDECAR_FORMAT,
        "export": fmt,
        "task": task.name,
        "strategy": ind.strategy_name,
        "steps_per_robot_step": ex.p,
        "k": k,
        "bound": _bound(ex, k),
        "n_nodes": ex.n_nodes,
        "n_choices": ex.n_choices,
        "n_entries": ex.nnz,
        "probabilities": "exact" if ex.prob_exact is not None else "float",
        "init": ex.init,
        "initial_choice_node": ex.init if ex.has_init_node else None,
        "ranges": {
            "goal": [0, ex.n_goal],
            "start": [ex.n_goal, ex.n_goal + ex.n_start],
            "steps": [ex.n_goal, ex.n_state_nodes],
            "pair": [ex.n_state_nodes, ex.n_state_nodes + n_pairs],
        },
        "goal_start_nodes": ex.goal_start_nodes.tolist(),
        "state_nodes": state_nodes,
        "pair_nodes": pairs,
        "phases": {"state": "a robot step's first phase: the adversary picks a sensor choice "
                            "(merged with the W coin when p=2) or, when p=1, the row at once",
                   "pair": "the adversary picks a row of the executed pair (p=2 only)",
                   "init": "the adversary picks the start state within K0 (no reward)"},
    }


# ------------------------------------------------------------------------------------------------
class _ExportSummary:
    """``to_dict`` shared by the PRISM and DRN export records."""

    sidecar: dict[str, Any]
    steps_per_robot_step: int
    bound: int
    paths: tuple[Path, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the sidecar and the paths)."""
        return {"steps_per_robot_step": self.steps_per_robot_step, "bound": self.bound,
                "paths": [str(p) for p in self.paths], "sidecar": self.sidecar}


def _check_k(k: int) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
        raise ParameterError(f"k={shorten(k, 60)}: expected a number of robot steps, an integer "
                             ">= 0")
    if k > PRISM_INT_MAX:  # checked exactly (with p) by _bound; this refuses before any work
        raise ParameterError(f"k={shorten(k, 60)}: exceeds PRISM's integer range (2^31-1)")
    return int(k)


def _write_all(items: list[tuple[Path, Iterator[str] | str]]) -> None:
    """Write several files atomically: every temporary is complete before any is renamed."""
    with ExitStack() as stack:
        handles = [(stack.enter_context(atomic_open(p, "w")), body) for p, body in items]
        for fh, body in handles:
            if isinstance(body, str):
                fh.write(body)
            else:
                for chunk in body:
                    fh.write(chunk)


def _json_text(obj: Any) -> str:
    import json

    return json.dumps(json_safe(obj), indent=1) + "\n"
