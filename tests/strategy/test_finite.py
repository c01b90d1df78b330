"""Finite-memory strategies (design §1.4)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.sparse as sp

import jostle.tasks
from jostle.errors import ModelValidationError, ParameterError
from jostle.strategy import uniform
from jostle.strategy.finite import FiniteMemoryStrategy, from_stationary


def _two_mode() -> FiniteMemoryStrategy:
    # mode 0, reading 0: A1 and stay in mode 0 (1/2) or A2 and go to mode 1 (1/2)
    # mode 1, reading 0: A2 and stay in mode 1
    rows = [0, 0, 2]
    cols = [0 * 2 + 0, 1 * 2 + 1, 1 * 2 + 1]
    t = sp.csr_array(([0.5, 0.5, 1.0], (rows, cols)), shape=(4, 4))
    return FiniteMemoryStrategy("two", "reading", 2, 2, 2, t, 0, ("m0", "m1"))


def test_distributions() -> None:
    s = _two_mode()
    ad = s.action_distribution(np.array([0, 1, 0]), np.array([0, 0, 1])).toarray()
    np.testing.assert_allclose(ad, [[0.5, 0.5], [0.0, 1.0], [0.0, 0.0]], rtol=0, atol=0)
    nm = s.next_mode(np.array([0, 0]), np.array([0, 0]), np.array([0, 1])).toarray()
    np.testing.assert_allclose(nm, [[1.0, 0.0], [0.0, 1.0]], rtol=0, atol=0)
    assert s.mode_label(1) == "m1"


def test_from_stationary_same_table() -> None:
    t = jostle.tasks.three_state()
    u = uniform(t)
    f = from_stationary(t, u)
    assert f.n_modes == 1 and f.information == "state"
    np.testing.assert_array_equal(f.table.toarray(), u.table.toarray())


def test_validation_messages() -> None:
    bad = sp.csr_array(([0.5], ([0], [0])), shape=(4, 4))
    with pytest.raises(ModelValidationError, match=re.escape("mode 0, reading 0 sums to 0.5")):
        FiniteMemoryStrategy("x", "reading", 2, 2, 2, bad)
    with pytest.raises(ModelValidationError, match=re.escape("expected (4, 4)")):
        FiniteMemoryStrategy("x", "reading", 2, 2, 2, sp.csr_array((3, 4)))
    with pytest.raises(ModelValidationError, match=re.escape("initial_mode=5")):
        FiniteMemoryStrategy("x", "reading", 2, 2, 2, sp.csr_array((4, 4)), 5)
    with pytest.raises(ModelValidationError, match=re.escape("n_modes=0")):
        FiniteMemoryStrategy("x", "reading", 0, 2, 2, sp.csr_array((0, 0)))
    with pytest.raises(ParameterError, match="information"):
        FiniteMemoryStrategy("x", "knowledge", 1, 2, 2, sp.csr_array((2, 2)))
    with pytest.raises(ParameterError, match=re.escape("mode out of range 0..1")):
        _two_mode().action_distribution(np.array([2]), np.array([0]))
