"""Exports of an induced model for model checkers: PRISM language, Storm's DRN, and DOT (design §4).

An :class:`~jostle.induced.InducedModel` has no robot choice left: its open choices (the sensor
choice of a state and the row of each executed pair, thesis §2.2.2, §3.6) belong to the adversary,
so it is a Markov decision process whose scheduler *is* the adversary.  The exports write that
MDP explicitly, with one variable (PRISM) or one state index (DRN) over all its *nodes*:

* **state nodes**, one per task state, in the order goal states, then non-goal start states, then
  the other non-goal states (each block by our index), so that the label ``"goal"``, the reward
  ``"steps"`` and the label ``"start"`` are index ranges;
* **pair nodes** (only when ``p = 2``), one per executed pair (state, action), by pair index;
* an **initial choice node** (last) when the start knowledge state K0 has more than one state: its
  choices, one per start state (by our index), let the adversary pick the start (§1.5 of the
  design), with no reward.

One robot step is exactly ``p`` MDP transitions, with ``p`` as small as the model allows (ours:
the thesis does not discuss encodings).  The adversary's pick of a sensor choice is always merged
into the state node: a nondeterministic choice among the distributions over executed pairs, one per
sensor choice, is exactly "the adversary picks the sensor choice, then the robot's coins pick the
pair".  Then:

* ``p = 1`` when every sensor choice either executes a single pair (its choices become the rows of
  that pair: the adversary picks the sensor choice and the row at once, with no coin between) or
  executes only pairs that have a single row (one choice, the W-weighted mixture of those rows);
* ``p = 2`` otherwise (a coin between two adversary choices): state node --[adversary: sensor
  choice; chance: W]--> pair node --[adversary: row; chance: row]--> state node.

Goal states are absorbing self-loops (every analysis stops at the goal), dead ends (non-goal states
where no action applies) self-loops with reward, so they never reach the goal.  The reward
``"steps"`` is 1 on every non-goal state node (a step's first phase) and 0 elsewhere, so
``R{"steps"}max=? [F "goal"]`` is the worst-case expected number of robot steps (infinity where the
goal is not reached with probability 1, as in jostle), and ``Pmin=? [F "goal"]`` the worst reach
probability; from the initial node they are the max, resp. min, over K0 (what
``ExpectedSteps.start`` and ``ReachProbability.start`` report).  ``Pmin=? [F<=m "goal"]`` with
``m = p*k (+1 with an initial choice node)`` is the worst probability of success within ``k`` robot
steps.  Because the initial choice is the scheduler's, ``R{"steps"}min`` at the initial node is the
*min* over K0 of the best case; the ``filter(max, ..., "start")`` property gives the max over K0
(what jostle's ``expected_steps(..., adversary="best").start`` reports; filters are evaluated by the
Storm and PRISM command-line tools).

Probabilities are written as exact fractions (``1/3``) when the task and the strategy carry exact
values (``probabilities="auto"`` on models up to :data:`EXACT_LIMIT` entries, or ``"exact"``),
otherwise as shortest round-trip decimals (``repr`` of the float64).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from jostle._atomic import atomic_open, json_safe
from jostle._validate import check_choice, shorten
from jostle.errors import ParameterError
from jostle.induced import InducedModel

__all__ = [
    "DOT_LIMIT",
    "EXACT_LIMIT",
    "DotExport",
    "DrnExport",
    "PrismExport",
    "to_dot",
    "to_drn",
    "to_prism",
    "write_dot",
    "write_drn",
    "write_prism",
]

#: Largest number of MDP entries for which ``probabilities="auto"`` writes exact fractions.
EXACT_LIMIT = 200_000
#: Default largest number of graph nodes :func:`to_dot` draws without ``force=True``.
DOT_LIMIT = 300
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


def _prism_commands(ex: _Explicit) -> Iterator[str]:
    """The commands ``[] s=i -> p1:(s'=t1) + ...;`` in node and choice order, in chunks."""
    for lo, hi in _node_chunks(ex):
        c_lo, c_hi = int(ex.choice_ptr[lo]), int(ex.choice_ptr[hi])
        e_lo, e_hi = int(ex.entry_ptr[c_lo]), int(ex.entry_ptr[c_hi])
        c_node = np.repeat(np.arange(lo, hi, dtype=np.int64), np.diff(ex.choice_ptr[lo:hi + 1]))
        head = "  [] s=" + _int_strings(c_node) + " -> "
        ps = _prob_strings(ex, e_lo, e_hi)
        ts = _int_strings(ex.target[e_lo:e_hi])
        last = np.zeros(e_hi - e_lo, dtype=bool)
        last[ex.entry_ptr[c_lo + 1:c_hi + 1] - e_lo - 1] = True
        sep = np.where(last, ");\n", ") + ").astype(object)
        body = ps + ":(s'=" + ts + sep
        yield _interleave(head, body, ex.entry_ptr[c_lo:c_hi + 1])


def _drn_lines(ex: _Explicit) -> Iterator[str]:
    """The ``@model`` section of a DRN file, in chunks."""
    rew = np.zeros(ex.n_nodes, dtype=np.int64)
    rew[ex.n_goal:ex.n_state_nodes] = 1
    for lo, hi in _node_chunks(ex):
        c_lo, c_hi = int(ex.choice_ptr[lo]), int(ex.choice_ptr[hi])
        e_lo, e_hi = int(ex.entry_ptr[c_lo]), int(ex.entry_ptr[c_hi])
        nodes = np.arange(lo, hi, dtype=np.int64)
        labels = np.full(hi - lo, "", dtype=object)
        labels[nodes < ex.n_goal] = " goal"
        in_start = ((nodes >= ex.n_goal) & (nodes < ex.n_goal + ex.n_start)) | np.isin(
            nodes, ex.goal_start_nodes)
        labels[in_start] = labels[in_start] + " start"
        if lo <= ex.init < hi:
            labels[ex.init - lo] = " init" + labels[ex.init - lo]
        state_line = ("state " + _int_strings(nodes) + " ["
                      + _int_strings(rew[lo:hi]) + "]" + labels + "\n")
        c_node = np.repeat(nodes, np.diff(ex.choice_ptr[lo:hi + 1]))
        local = np.arange(c_lo, c_hi, dtype=np.int64) - ex.choice_ptr[c_node]
        action_line = "\taction " + _int_strings(local) + "\n"
        entry_line = ("\t\t" + _int_strings(ex.target[e_lo:e_hi]) + " : "
                      + _prob_strings(ex, e_lo, e_hi) + "\n")
        yield _interleave_nodes(state_line, action_line, entry_line, ex, lo, c_lo, c_hi, e_lo)


def _interleave_nodes(state_line: np.ndarray, action_line: np.ndarray, entry_line: np.ndarray,
                      ex: _Explicit, lo_node: int, c_lo: int, c_hi: int, e_lo: int) -> str:
    """state line, then per choice its action line and its entry lines, for a block of nodes."""
    n_nodes = len(state_line)
    n_ch = c_hi - c_lo
    n_en = len(entry_line)
    total = n_nodes + n_ch + n_en
    out = np.empty(total, dtype=object)
    nodes = np.arange(n_nodes, dtype=np.int64)
    cp = ex.choice_ptr[lo_node:lo_node + n_nodes + 1] - c_lo  # local choice ptr per node
    ep = ex.entry_ptr[c_lo:c_hi + 1] - e_lo  # local entry ptr per choice
    node_pos = nodes + cp[:-1] + ep[cp[:-1]]
    ch = np.arange(n_ch, dtype=np.int64)
    ch_node = np.repeat(nodes, np.diff(cp))
    ch_pos = ch + ch_node + 1 + ep[:-1]
    en = np.arange(n_en, dtype=np.int64)
    en_ch = np.repeat(ch, np.diff(ep))
    en_pos = en + en_ch + 1 + ch_node[en_ch] + 1
    out[node_pos] = state_line
    out[ch_pos] = action_line
    out[en_pos] = entry_line
    return "".join(out.tolist())


def _prism_header(ind: InducedModel, ex: _Explicit) -> str:
    n_pair = int((ex.node_pair >= 0).sum())
    blocks = [("goal", 0, ex.n_goal), ("non-goal start", ex.n_goal, ex.n_goal + ex.n_start),
              ("other non-goal", ex.n_goal + ex.n_start, ex.n_state_nodes),
              ("pair", ex.n_state_nodes, ex.n_state_nodes + n_pair)]
    desc = ", ".join(f"{name} {lo}..{hi - 1}" for name, lo, hi in blocks if hi > lo)
    if ex.has_init_node:
        desc += f", initial choice {ex.init}"
    return (f"// jostle export: task {ind.task.name!r} under strategy {ind.strategy_name!r}\n"
            f"// nodes: {desc}\n"
            f"// one robot step = {ex.p} transition(s); the sidecar .json maps indices to labels\n"
            "mdp\n\nmodule induced\n"
            f"  s : [0..{ex.n_nodes - 1}] init {ex.init};\n")


def _start_expr(ex: _Explicit) -> str:
    parts = []
    if ex.n_start:
        parts.append(f"(s>={ex.n_goal} & s<{ex.n_goal + ex.n_start})")
    parts += [f"s={int(i)}" for i in ex.goal_start_nodes]
    return " | ".join(parts)


def _prism_footer(ex: _Explicit) -> str:
    return ("endmodule\n\n"
            f"label \"goal\" = s<{ex.n_goal};\n"
            f"label \"start\" = {_start_expr(ex)};\n\n"
            "rewards \"steps\"\n"
            f"  s>={ex.n_goal} & s<{ex.n_state_nodes} : 1;\n"
            "endrewards\n")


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


def _properties(ex: _Explicit, k: int) -> str:
    m = _bound(ex, k)
    return ("// worst-case probability of reaching the goal (jostle: reach_probability().start)\n"
            "Pmin=? [ F \"goal\" ];\n"
            "// worst-case expected robot steps (jostle: expected_steps(adversary=\"worst\").start)"
            "\n"
            "R{\"steps\"}max=? [ F \"goal\" ];\n"
            "// best-case expected robot steps; at the initial node the min over K0\n"
            "R{\"steps\"}min=? [ F \"goal\" ];\n"
            f"// worst-case probability of success within k={k} robot steps "
            f"(m = {ex.p}*{k}{' + 1' if ex.has_init_node else ''})\n"
            f"Pmin=? [ F<={m} \"goal\" ];\n"
            "// best-case expected steps, max over K0 (jostle: "
            "expected_steps(adversary=\"best\").start)\n"
            "filter(max, R{\"steps\"}min=? [ F \"goal\" ], \"start\");\n")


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


@dataclass(frozen=True, eq=False)
class PrismExport(_ExportSummary):
    """A PRISM-language MDP of an induced model, its properties and the index sidecar.

    Attributes
    ----------
    model : str
        The ``.prism`` text (an ``mdp`` with one module over ``s``); empty when returned by
        :func:`write_prism`, which streams it to the file.
    properties : str
        The ``.props`` text.
    sidecar : dict
        JSON-ready map from PRISM indices to our state labels and phases.
    steps_per_robot_step : int
        ``p``: MDP transitions per robot step (1 or 2).
    bound : int
        ``m`` of ``Pmin=? [F<=m "goal"]`` for the ``k`` robot steps asked.
    paths : tuple of Path
        Files written by :func:`write_prism` (empty from :func:`to_prism`).
    """

    model: str
    properties: str
    sidecar: dict[str, Any]
    steps_per_robot_step: int
    bound: int
    paths: tuple[Path, ...] = field(default=())


    def __repr__(self) -> str:
        return (f"PrismExport(n_nodes={self.sidecar.get('n_nodes')}, "
                f"p={self.steps_per_robot_step}, bound={self.bound})")


@dataclass(frozen=True, eq=False)
class DrnExport(_ExportSummary):
    """A DRN (Storm's explicit format) MDP of an induced model, with its sidecar.

    ``text`` is empty when written by :func:`write_drn` (streamed to the file).
    """

    text: str
    sidecar: dict[str, Any]
    steps_per_robot_step: int
    bound: int
    paths: tuple[Path, ...] = field(default=())


    def __repr__(self) -> str:
        return f"DrnExport(n_nodes={self.sidecar.get('n_nodes')}, p={self.steps_per_robot_step})"


@dataclass(frozen=True, eq=False)
class DotExport:
    """A DOT graph of a small induced model."""

    text: str
    n_nodes: int
    paths: tuple[Path, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"n_nodes": self.n_nodes, "paths": [str(p) for p in self.paths]}


def _check_k(k: int) -> int:
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
        raise ParameterError(f"k={shorten(k, 60)}: expected a number of robot steps, an integer "
                             ">= 0")
    if k > PRISM_INT_MAX:  # checked exactly (with p) by _bound; this refuses before any work
        raise ParameterError(f"k={shorten(k, 60)}: exceeds PRISM's integer range (2^31-1)")
    return int(k)


def to_prism(ind: InducedModel, *, k: int = 10, probabilities: str = "auto") -> PrismExport:
    """Export an induced model as a PRISM-language MDP whose scheduler is the adversary.

    Parameters
    ----------
    ind : InducedModel
        A task under a strategy (every open choice the adversary's).
    k : int
        Robot steps of the bounded property ``Pmin=? [F<=m "goal"]``, ``m = p*k (+1)``.
    probabilities : {"auto", "exact", "float"}
        Exact fractions (``"auto"``: when available and the model has at most
        :data:`EXACT_LIMIT` entries), or shortest round-trip decimals.

    Returns
    -------
    PrismExport
        Model text, properties text and the JSON sidecar.

    Raises
    ------
    ParameterError
        On a bad ``k`` or ``probabilities``, or ``"exact"`` without exact data.

    Notes
    -----
    The encoding (nodes, ``p``, rewards, labels) is described in the module docstring and in
    ``docs/export.md``.  Storm's or PRISM's ``R{"steps"}max=? [F "goal"]`` equals
    ``expected_steps(ind, adversary="worst").start`` and ``Pmin=? [F "goal"]`` equals
    ``reach_probability(ind).start``.

    References
    ----------
    .. [1] M. Erdmann, On Probabilistic Strategies for Robot Tasks, MIT, 1989, §2.2.2, §3.6.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.induced import induce
    >>> from jostle.strategy import uniform
    >>> t = jostle.tasks.three_state()
    >>> ex = to_prism(induce(t, uniform(t)))
    >>> ex.steps_per_robot_step, ex.bound
    (2, 21)
    >>> print(ex.properties.splitlines()[1])
    Pmin=? [ F "goal" ];
    """
    kk = _check_k(k)
    ex = _explicit(ind, probabilities=probabilities)
    text = _prism_header(ind, ex) + "".join(_prism_commands(ex)) + _prism_footer(ex)
    return PrismExport(text, _properties(ex, kk), _sidecar(ind, ex, kk, "prism"), ex.p,
                       _bound(ex, kk))


def _companions(path: Path) -> tuple[Path, Path]:
    props, side = path.with_suffix(".props"), path.with_suffix(".json")
    if path in (props, side):
        raise ParameterError(
            f"path {str(path)!r}: its .props/.json companions would overwrite it; expected a "
            "name ending in .prism or .nm")
    return props, side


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


def write_prism(ind: InducedModel, path: str | os.PathLike[str], *, k: int = 10,
                probabilities: str = "auto") -> PrismExport:
    """Write :func:`to_prism` to ``path``, its ``.props`` and ``.json`` sidecar beside it.

    Parameters
    ----------
    ind : InducedModel
    path : path-like
        The model file (``.prism`` or ``.nm``); ``path.with_suffix(".props")`` and
        ``path.with_suffix(".json")`` are written too.
    k : int
        Robot steps of the bounded property.
    probabilities : {"auto", "exact", "float"}

    Returns
    -------
    PrismExport
        With ``paths`` = (model, properties, sidecar) and an empty ``model`` (the text is streamed
        to the file, for large models).

    Raises
    ------
    ParameterError
        As :func:`to_prism`, or when a companion file name would equal ``path``.

    Notes
    -----
    Every file goes to a temporary beside its target first; nothing is renamed until all three
    are complete, and an error leaves the previous files untouched.
    """
    kk = _check_k(k)
    target = Path(path)
    props, side = _companions(target)
    ex = _explicit(ind, probabilities=probabilities)

    def body() -> Iterator[str]:
        yield _prism_header(ind, ex)
        yield from _prism_commands(ex)
        yield _prism_footer(ex)

    sidecar = _sidecar(ind, ex, kk, "prism")
    properties = _properties(ex, kk)
    _write_all([(target, body()), (props, properties), (side, _json_text(sidecar))])
    return PrismExport("", properties, sidecar, ex.p, _bound(ex, kk), (target, props, side))


def _drn_header(ind: InducedModel, ex: _Explicit) -> str:
    vt = "rational" if ex.prob_exact is not None else "double"
    return (f"// jostle export: task {ind.task.name!r} under strategy {ind.strategy_name!r}\n"
            f"// one robot step = {ex.p} transition(s); labels goal, start, init; reward steps\n"
            "@type: MDP\n"
            f"@value_type: {vt}\n"
            "@parameters\n\n"
            "@reward_models\nsteps\n"
            f"@nr_states\n{ex.n_nodes}\n"
            f"@nr_choices\n{ex.n_choices}\n"
            "@model\n")


def to_drn(ind: InducedModel, *, k: int = 10, probabilities: str = "auto") -> DrnExport:
    """Export an induced model in Storm's explicit DRN format (same encoding as :func:`to_prism`).

    Parameters
    ----------
    ind : InducedModel
    k : int
        Robot steps of the bounded property recorded in the sidecar (``bound``).
    probabilities : {"auto", "exact", "float"}
        ``@value_type: rational`` with exact fractions, or ``double``.

    Returns
    -------
    DrnExport
        The text (labels ``goal``, ``start``, ``init``; state reward model ``steps``), loadable by
        ``stormpy.build_model_from_drn``, and the sidecar.

    Raises
    ------
    ParameterError
        On a bad ``k`` or ``probabilities``.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.induced import induce
    >>> from jostle.strategy import uniform
    >>> t = jostle.tasks.random_walk(2)
    >>> print(to_drn(induce(t, uniform(t))).text.splitlines()[2])
    @type: MDP
    """
    kk = _check_k(k)
    ex = _explicit(ind, probabilities=probabilities)
    text = _drn_header(ind, ex) + "".join(_drn_lines(ex))
    return DrnExport(text, _sidecar(ind, ex, kk, "drn"), ex.p, _bound(ex, kk))


def write_drn(ind: InducedModel, path: str | os.PathLike[str], *, k: int = 10,
              probabilities: str = "auto") -> DrnExport:
    """Stream :func:`to_drn` to ``path`` (for 10^6-node models) with a ``.json`` sidecar.

    Parameters
    ----------
    ind : InducedModel
    path : path-like
        The ``.drn`` file; ``path.with_suffix(".json")`` holds the sidecar.
    k : int
    probabilities : {"auto", "exact", "float"}

    Returns
    -------
    DrnExport
        With empty ``text`` and ``paths`` = (model, sidecar).

    Raises
    ------
    ParameterError
        As :func:`to_drn`, or when ``path`` ends in ``.json``.
    """
    kk = _check_k(k)
    target = Path(path)
    side = target.with_suffix(".json")
    if side == target:
        raise ParameterError(f"path {str(target)!r}: expected a name ending in .drn")
    ex = _explicit(ind, probabilities=probabilities)
    sidecar = _sidecar(ind, ex, kk, "drn")

    def body() -> Iterator[str]:
        yield _drn_header(ind, ex)
        yield from _drn_lines(ex)

    _write_all([(target, body()), (side, _json_text(sidecar))])
    return DrnExport("", sidecar, ex.p, _bound(ex, kk), (target, side))


# ------------------------------------------------------------------------------------------------
def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _fmt_p(x: float) -> str:
    return f"{x:.4g}"


def to_dot(ind: InducedModel, *, max_nodes: int = DOT_LIMIT, force: bool = False) -> DotExport:
    """A DOT graph of a small induced model: states, sensor choices, pairs and adversary rows.

    States are ellipses (goal: double circle; start: bold), labelled with our names.  When a
    state has several sensor choices each is a small diamond (the adversary's pick).  Each executed
    pair (state, action) is a box reached with the strategy's probability; a pair with several
    rows has one diamond per row (the adversary's pick), from which chance edges lead to the next
    states; a single-row pair leads to them directly.

    Parameters
    ----------
    ind : InducedModel
    max_nodes : int
        Refuse graphs with more nodes than this unless ``force``.
    force : bool
        Draw whatever the size.

    Returns
    -------
    DotExport

    Raises
    ------
    ParameterError
        When the graph would have more than ``max_nodes`` nodes and ``force`` is False.

    Examples
    --------
    >>> import jostle.tasks
    >>> from jostle.induced import induce
    >>> from jostle.strategy import uniform
    >>> t = jostle.tasks.three_state()
    >>> to_dot(induce(t, uniform(t))).text.splitlines()[0]
    'digraph "three-state" {'
    """
    m = ind.model
    n = m.n_states
    goal = np.asarray(ind.goal, dtype=bool)
    free = goal | np.asarray(m.implicit_stay, dtype=bool)
    W = ind.W
    sc_ptr = np.asarray(ind.sc_ptr, dtype=np.int64)
    n_sc = np.diff(sc_ptr)
    sc_state = np.repeat(np.arange(n), n_sc)
    active_sc = ~free[sc_state]
    multi_sc_nodes = int((active_sc & (n_sc[sc_state] > 1)).sum())
    ex_pairs = np.unique(W.indices[np.repeat(active_sc, np.diff(W.indptr))]) if W.nnz else \
        np.empty(0, dtype=np.int64)
    n_rows = np.diff(np.asarray(m.pair_ptr))
    row_nodes = int(n_rows[ex_pairs][n_rows[ex_pairs] > 1].sum())
    total = n + multi_sc_nodes + len(ex_pairs) + row_nodes
    if total > max_nodes and not force:
        raise ParameterError(
            f"to_dot: the graph of {ind.task.name!r} has {total} nodes; expected at most "
            f"max_nodes={max_nodes} (pass force=True to draw it anyway)")
    names = ind.task.state_names
    lines = [f"digraph {_q(ind.task.name)} {{",
             f"  label={_q(f'{ind.task.name} under {ind.strategy_name}')};",
             "  rankdir=LR;", "  node [fontsize=10]; edge [fontsize=9];"]
    for s in range(n):
        attrs = ["shape=doublecircle" if goal[s] else "shape=ellipse"]
        if ind.start[s]:
            attrs.append("style=bold")
        lines.append(f"  s{s} [label={_q(names[s])}, {', '.join(attrs)}];")
    for q in ex_pairs:
        s = int(m.pair_state[q])
        lines.append(f"  p{q} [label={_q(f'{names[s]}, {m.action_label(int(m.pair_action[q]))}')}, "
                     "shape=box];")
        lo, hi = int(m.pair_ptr[q]), int(m.pair_ptr[q + 1])
        for r in range(lo, hi):
            src = f"p{q}"
            if hi - lo > 1:
                lines.append(f"  r{r} [label={_q(f'choice {r - lo}')}, shape=diamond, "
                             "style=filled, fillcolor=lightgray];")
                lines.append(f"  p{q} -> r{r} [style=dashed];")
                src = f"r{r}"
            t, pr = m.row_entries(r)
            for tt, pp in zip(t.tolist(), pr.tolist()):
                lines.append(f"  {src} -> s{tt} [label={_q(_fmt_p(pp))}];")
    for s in range(n):
        if free[s]:
            continue
        for j in range(int(sc_ptr[s]), int(sc_ptr[s + 1])):
            src = f"s{s}"
            if n_sc[s] > 1:
                lines.append(f"  c{j} [label={_q(f'sensor choice {j - int(sc_ptr[s])}')}, "
                             "shape=diamond, style=filled, fillcolor=lightgray];")
                lines.append(f"  s{s} -> c{j} [style=dashed];")
                src = f"c{j}"
            for k in range(int(W.indptr[j]), int(W.indptr[j + 1])):
                lines.append(f"  {src} -> p{int(W.indices[k])} "
                             f"[label={_q(_fmt_p(float(W.data[k])))}, color=blue];")
    lines.append("}")
    return DotExport("\n".join(lines) + "\n", total)


def write_dot(ind: InducedModel, path: str | os.PathLike[str], *, max_nodes: int = DOT_LIMIT,
              force: bool = False) -> DotExport:
    """Write :func:`to_dot` to ``path`` atomically.

    Parameters
    ----------
    ind : InducedModel
    path : path-like
    max_nodes : int
    force : bool

    Returns
    -------
    DotExport
        With ``paths`` = (path,).

    Raises
    ------
    ParameterError
        As :func:`to_dot`.
    """
    ex = to_dot(ind, max_nodes=max_nodes, force=force)
    target = Path(path)
    _write_all([(target, ex.text)])
    return dataclasses.replace(ex, paths=(target,))
