"""The PRISM-language export: an ``mdp`` with one module over ``s``, its properties and sidecar.

The encoding is described in :mod:`jostle.io.export`.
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
    _interleave,
    _json_text,
    _node_chunks,
    _prob_strings,
    _sidecar,
    _write_all,
)

__all__ = ["PrismExport", "to_prism", "write_prism"]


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
