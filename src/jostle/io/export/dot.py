"""The DOT export: a drawing of a small induced model (states, sensor choices, pairs, rows)."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jostle.errors import ParameterError
from jostle.induced import InducedModel
from jostle.io.export._layout import _write_all

__all__ = ["DOT_LIMIT", "DotExport", "to_dot", "write_dot"]

#: Default largest number of graph nodes :func:`to_dot` draws without ``force=True``.
DOT_LIMIT = 300


@dataclass(frozen=True, eq=False)
class DotExport:
    """A DOT graph of a small induced model."""

    text: str
    n_nodes: int
    paths: tuple[Path, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"n_nodes": self.n_nodes, "paths": [str(p) for p in self.paths]}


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
