"""Model files on the command line: ``MODEL.drn`` / ``MODEL.tra`` with ``--goal`` and ``--choices``.

Shared by ``jostle analyze`` and ``jostle plan``/``compare`` (issue 11): a TASK argument ending in
``.drn`` or ``.tra`` is read by :func:`jostle.io.explicit.load_model`, with the goal states given by
label (``--goal LABEL``, repeatable) and the file's choices mapped to the adversary (default) or
to robot actions (``--choices actions``).
"""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

from jostle.errors import ParameterError

if TYPE_CHECKING:
    from jostle.io.explicit import ExplicitModel
    from jostle.model.task import Task

__all__ = ["add_model_arguments", "is_model_file", "load_model_task"]


def is_model_file(spec: str) -> bool:
    """True when a TASK argument names a DRN or PRISM-explicit model file."""
    from jostle.io.explicit import is_model_file as _is

    return _is(spec)


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--goal`` and ``--choices`` (for model files) to a subcommand's parser."""
    p.add_argument("--goal", action="append", default=None, metavar="LABEL",
                   help="model files (.drn, .tra): the goal states by label (repeatable: their "
                   "union)")
    p.add_argument("--choices", choices=("adversary", "actions"), default="adversary",
                   help="model files: the file's nondeterministic choices as the adversary's "
                   "(default; worst = Rmax, best = Rmin, P(reach) = Pmin) or as robot actions")


def load_model_task(spec: str, args: argparse.Namespace) -> tuple[Task, ExplicitModel, float]:
    """Read a model file named on the command line.

    Returns
    -------
    (Task, ExplicitModel, seconds spent loading)

    Raises
    ------
    ParameterError
        When ``--goal`` is missing (the message lists the file's labels).
    """
    from jostle.io.explicit import load_model

    goal: list[str] | None = getattr(args, "goal", None)
    choices: str = getattr(args, "choices", "adversary")
    t0 = time.perf_counter()
    if not goal:
        from jostle.errors import ModelValidationError

        try:
            load_model(spec, goal=(), choices=choices)
        except ModelValidationError as e:  # names the file's labels
            raise ParameterError(f"--goal LABEL is required for a model file; {e}") from None
        raise ParameterError("--goal LABEL is required for a model file")
    em = load_model(spec, goal=tuple(goal), choices=choices)
    return em.task, em, time.perf_counter() - t0
