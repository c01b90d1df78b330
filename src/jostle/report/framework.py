"""The building blocks of ``jostle reproduce``: claims, checks, sections and the run context.

A *section* reproduces one thesis result: it states the claim, the thesis's figure where the thesis
gives one, our computed figure, the model and the command that produced it, optional PNG figures,
and a list of *checks* (computed value against the thesis's value with a stated tolerance).  The
thesis's numbers live in :class:`Claim` objects and are used for comparison only: no result is ever
taken from a claim.  The one exception is declared: a *calibrated* parameter
(:class:`jostle.calibration.Calibrated`, listed in ``Section.calibrated``) is fitted so that one
model output meets one claim; that claim's check is labelled ``kind="calibration"`` and every
other check ``kind="prediction"``, and the report's headline counts the two apart.

Each topic contributes a provider ``build(ctx) -> list[Section]`` in ``jostle.report.sections``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from jostle._atomic import json_safe
from jostle.calibration import Calibrated
from jostle.errors import ParameterError

__all__ = ["KINDS", "ROLES", "Check", "Claim", "ReportContext", "Section", "SectionProvider"]

#: The two kinds of check: a calibration (the figure a fit targets) or a prediction.
KINDS: tuple[str, ...] = ("prediction", "calibration")
#: Optional refinements of a check's kind.
ROLES: tuple[str, ...] = ("", "solver-check", "derivation", "consistency")


@dataclass(frozen=True)
class Claim:
    """A number the thesis states, kept for comparison only.

    Parameters
    ----------
    key : str
        Stable identifier, e.g. ``"fig1.17/uniform-worst"``.
    where : str
        Where the thesis states it (section, figure, or thesis-ch1.txt line range).
    text : str
        The claim in words.
    value : float or None
        The stated number, when there is one.
    rel_tol, abs_tol : float
        The tolerance a computed value must meet: ``|x - value| <= max(abs_tol, rel_tol*|value|)``.
    """

    key: str
    where: str
    text: str
    value: float | None = None
    rel_tol: float = 0.0
    abs_tol: float = 0.0

    def check(self, computed: float, *, name: str | None = None, note: str = "",
              kind: str = "prediction", role: str = "") -> Check:
        """Compare ``computed`` with the claim's value and return a :class:`Check`.

        ``kind`` is ``"calibration"`` when a fit targets this figure (then the check shows the
        fit worked, and is no evidence for the model), ``"prediction"`` otherwise; ``role``
        refines it (e.g. ``"solver-check"``, ``"derivation"``).
        """
        if self.value is None:
            raise ParameterError(f"claim {self.key!r} states no number to check against")
        tol = max(self.abs_tol, self.rel_tol * abs(self.value))
        ok = bool(math.isfinite(computed) and abs(computed - self.value) <= tol) or (
            math.isinf(self.value) and computed == self.value
        )
        return Check(
            name=name or self.key,
            computed=float(computed),
            expected=self.value,
            tolerance=tol,
            passed=ok,
            where=self.where,
            note=note,
            kind=kind,
            role=role,
            claim=self.key,
        )


@dataclass(frozen=True)
class Check:
    """One comparison of a computed figure against a stated or closed-form value.

    Parameters
    ----------
    name, computed, expected, tolerance, passed, where, note
        What is compared, the two numbers, the tolerance, the outcome, the source of the
        expected value and a remark.
    kind : {"prediction", "calibration"}
        ``"calibration"``: the figure a fit targets (it passes by construction of the fit);
        ``"prediction"``: everything else.
    role : str
        Optional refinement of the kind: ``"solver-check"`` (the expected value is typed into
        the model, so the check tests the solver, not the model), ``"derivation"`` (the
        figure is derived by a planner on its own), ``"consistency"``; "" when plain.
    claim : str
        Key of the :class:`Claim` the expected value comes from ("" when none).
    """

    name: str
    computed: float
    expected: float | None
    tolerance: float
    passed: bool
    where: str = ""
    note: str = ""
    kind: str = "prediction"
    role: str = ""
    claim: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(f"check {self.name!r}: kind={self.kind!r}; expected one of "
                                 f"{', '.join(map(repr, KINDS))}")
        if self.role not in ROLES:
            raise ParameterError(f"check {self.name!r}: role={self.role!r}; expected one of "
                                 f"{', '.join(map(repr, ROLES))}")

    @property
    def deviation(self) -> float | None:
        """``computed - expected`` (how far the figure lands), None without an expected value."""
        if self.expected is None or not math.isfinite(self.expected):
            return None
        return self.computed - self.expected

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return json_safe(
            {
                "name": self.name,
                "computed": self.computed,
                "expected": self.expected,
                "tolerance": self.tolerance,
                "passed": self.passed,
                "where": self.where,
                "note": self.note,
                "kind": self.kind,
                "role": self.role,
                "claim": self.claim,
                "deviation": self.deviation,
            }
        )


@dataclass
class Section:
    """One section of the report: a thesis result reproduced.

    ``ours`` holds the computed figures (JSON-ready); ``table`` optional rows for an HTML table
    (first row the header); ``figures`` PNG file names relative to the report folder;
    ``calibrated`` the parameters of the section's model fitted to a thesis figure
    (:class:`jostle.calibration.Calibrated`, empty when none is), whose targeted checks are
    labelled ``kind="calibration"``.
    """

    id: str
    title: str
    claim: str
    thesis: str
    ours: dict[str, Any]
    model: str
    command: str
    checks: list[Check] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    table: list[list[Any]] = field(default_factory=list)
    notes: str = ""
    seconds: float = 0.0
    error: str | None = None
    calibrated: list[Calibrated] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """True when no check failed and the section ran without error."""
        return self.error is None and all(c.passed for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return json_safe(
            {
                "id": self.id,
                "title": self.title,
                "claim": self.claim,
                "thesis": self.thesis,
                "ours": self.ours,
                "model": self.model,
                "command": self.command,
                "checks": [c.to_dict() for c in self.checks],
                "calibrated": [c.to_dict() for c in self.calibrated],
                "figures": self.figures,
                "table": self.table,
                "notes": self.notes,
                "seconds": round(self.seconds, 3),
                "passed": self.passed,
                "error": self.error,
            }
        )


@dataclass
class ReportContext:
    """What a section provider gets: where to write figures, the quick flag, the seed.

    ``refit``: run every calibration fit again in this run and use its result, instead of the
    cached value declared in the model (fits that are cheap run in every report anyway).

    Providers must write figures only through :meth:`figure_path` and keep ``--quick`` runs of all
    providers together under a minute on 2 cores (full runs: a few minutes).
    """

    out_dir: Path
    quick: bool = False
    seed: int = 20261213
    log: Callable[[str], None] = field(default=lambda msg: None)
    refit: bool = False

    def figure_path(self, name: str) -> Path:
        """Path for a PNG figure named ``name`` (``.png`` appended when missing)."""
        if not name.endswith(".png"):
            name += ".png"
        path = self.out_dir / "figures" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def rel(self, path: Path) -> str:
        """A figure's path relative to the report folder (what Section.figures holds)."""
        return str(path.relative_to(self.out_dir))

    @contextmanager
    def timed(self, what: str) -> Iterator[None]:
        """Log the start and duration of a piece of work."""
        t0 = time.perf_counter()
        self.log(f"{what} ...")
        yield
        self.log(f"{what}: {time.perf_counter() - t0:.1f} s")


SectionProvider = Callable[[ReportContext], list[Section]]
