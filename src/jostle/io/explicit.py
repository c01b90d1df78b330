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

Modules: :mod:`jostle.io.drn` (the DRN reader, its fast and slow scanners),
:mod:`jostle.io.prism_explicit` (the ``.tra``/``.lab``/``.sta``/``.srew``/``.trew`` readers) and
``jostle.io._explicit_model`` (:class:`ExplicitModel` and the builder both readers share); the
public names are re-exported here.  A FIFO, a device or a directory given as a model file is
refused with a one-line error, without blocking.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from jostle.errors import ModelValidationError
from jostle.io._explicit_model import ADVERSARY_ACTION, CHOICES, MODEL_SUFFIXES, ExplicitModel
from jostle.io.drn import read_drn
from jostle.io.prism_explicit import read_prism

__all__ = ["ADVERSARY_ACTION", "CHOICES", "MODEL_SUFFIXES", "ExplicitModel", "is_model_file",
           "load_model", "read_drn", "read_prism"]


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
