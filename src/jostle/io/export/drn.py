"""The DRN export (Storm's explicit format), streamed for large models, with its sidecar.

The encoding (the same as the PRISM export's) is described in :mod:`jostle.io.export`.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from jostle.errors import ParameterError
from jostle.induced import InducedModel
from jostle.io.export._layout import (
    _bound,
    _check_k,
    _Explicit,
    _explicit,
    _ExportSummary,
    _int_strings,
    _json_text,
    _node_chunks,
    _prob_strings,
    _sidecar,
    _write_all,
)

__all__ = ["DrnExport", "to_drn", "write_drn"]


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
