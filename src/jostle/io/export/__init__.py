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

Modules: ``_layout`` (the explicit MDP, its text chunks and the sidecar, shared by the writers),
``prism`` (:func:`to_prism`, :func:`write_prism`), ``drn`` (:func:`to_drn`, :func:`write_drn`) and
``dot`` (:func:`to_dot`, :func:`write_dot`); every public name is re-exported here.
"""

from jostle.io.export._layout import EXACT_LIMIT, PRISM_INT_MAX, SIDECAR_FORMAT
from jostle.io.export.dot import DOT_LIMIT, DotExport, to_dot, write_dot
from jostle.io.export.drn import DrnExport, to_drn, write_drn
from jostle.io.export.prism import PrismExport, to_prism, write_prism

__all__ = [
    "DOT_LIMIT",
    "EXACT_LIMIT",
    "PRISM_INT_MAX",
    "SIDECAR_FORMAT",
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
