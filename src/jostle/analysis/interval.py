"""Analyses of interval models: an induced model whose rows are sets of distributions (issue 17).

An :class:`IntervalModel` is an :class:`~jostle.induced.InducedModel` (its rows are the nominal
distributions) plus an ambiguity set per row (:mod:`jostle.model.ambiguity`).  The adversary
picks, at every visit, a sensor choice, a row of each executed pair, and any distribution inside
that row's set (interval MDP semantics: the choice may change from visit to visit; memoryless
choices suffice for every quantity here).  Every Bellman step solves the adversary's inner
problem exactly by sorting (the vertex of :meth:`IntervalSet.extreme`, each row's order kept
between steps and re-sorted only where the values change it), never by enumerating vertices.

* :func:`interval_qualitative`: graph fixpoints that ask each row whether its set has a member on
  a given state set, by compiled breadth-first searches on edge arrays (Pmin = 0 guessed from the
  search's ranks and verified, else a layered attractor).
* :func:`interval_expected_steps`: certified worst or best expected robot steps by (modified)
  policy iteration over the adversary's greedy (sorted-vertex) choices, each evaluation a sparse
  linear solve of a plain Markov chain, closed by a certificate from the Bellman residual (Notes).
* :func:`interval_reach_probability`: Pmin by interval iteration.

This module is the entry point: the code lives in ``_interval_model`` (the model, graph helpers),
``_interval_qual``, ``_interval_bellman`` (inner problem, Bellman operator), ``_interval_steps``
and ``_interval_reach``.
"""

from __future__ import annotations

from jostle.analysis._interval_bellman import _Inner as _Inner
from jostle.analysis._interval_bellman import _sweep as _sweep
from jostle.analysis._interval_model import IntervalModel
from jostle.analysis._interval_qual import IntervalQualitative, interval_qualitative
from jostle.analysis._interval_qual import _forced_layered as _forced_layered
from jostle.analysis._interval_qual import _Graph as _Graph
from jostle.analysis._interval_qual import _qualitative_reference as _qualitative_reference
from jostle.analysis._interval_reach import IntervalReach, interval_reach_probability
from jostle.analysis._interval_steps import IntervalSteps, interval_expected_steps

__all__ = [
    "IntervalModel",
    "IntervalQualitative",
    "IntervalReach",
    "IntervalSteps",
    "interval_expected_steps",
    "interval_qualitative",
    "interval_reach_probability",
]
