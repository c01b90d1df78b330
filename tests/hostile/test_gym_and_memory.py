"""The Gymnasium env's inputs, and the PARDISO memory guard (issue 12, items 3 and 4)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from jostle.analysis import _memory
from jostle.errors import ParameterError, StateLimitError

# --- Gymnasium --------------------------------------------------------------------------------

@pytest.fixture
def env() -> object:
    gym = pytest.importorskip("jostle.gym")
    return gym.PegInHoleEnv(horizon=5)


@pytest.mark.parametrize("action", [[np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf]])
def test_nan_action_refused(env: object, action: list[float]) -> None:
    env.reset(seed=1)  # type: ignore[attr-defined]
    with pytest.raises(ParameterError, match="expected finite numbers"):
        env.step(np.array(action, dtype=np.float32))  # type: ignore[attr-defined]


@pytest.mark.parametrize("start", [[np.nan, 0, 0], [0, 0, np.inf], [1, 2], "abc"])
def test_bad_start_refused(env: object, start: object) -> None:
    with pytest.raises(ParameterError, match=r"options\['start'\]"):
        env.reset(seed=1, options={"start": start})  # type: ignore[attr-defined]


@pytest.mark.parametrize("flag", ["no", 0, 1, None])
def test_image_frame_must_be_a_bool(flag: object) -> None:
    gym = pytest.importorskip("jostle.gym")
    with pytest.raises(ParameterError, match=r"image_frame=.*expected True or False"):
        gym.PegInHoleEnv(image_frame=flag)  # type: ignore[arg-type]


def test_finite_episode_still_runs(env: object) -> None:
    obs, _ = env.reset(seed=3, options={"start": [1.0, 1.0, 0.0]})  # type: ignore[attr-defined]
    assert np.isfinite(obs).all()
    _, r, term, trunc, _ = env.step(np.zeros(3, dtype=np.float32))  # type: ignore[attr-defined]
    assert r == -1.0 and isinstance(term, bool) and isinstance(trunc, bool)


# --- PARDISO memory guard ---------------------------------------------------------------------

def test_estimate_closed_form() -> None:
    # 12 bytes x 2 x nnz x log2(n), plus the fixed workspace
    assert _memory.factor_memory_estimate(1024, 5000, workspace=0) == 12 * 2 * 5000 * 10
    assert _memory.factor_memory_estimate(2**20, 5 * 2**20) == (
        _memory.MKL_WORKSPACE_BYTES + 12 * 2 * 5 * 2**20 * 20)


def test_check_raises_with_the_amount(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_memory, "available_memory", lambda: 100 * 10**6)
    with pytest.raises(StateLimitError, match=r"would need about .* GB of memory; 100 MB "
                                              "available"):
        _memory.check_factor_memory(10**6, 5 * 10**6)
    monkeypatch.setattr(_memory, "available_memory", lambda: None)
    assert _memory.check_factor_memory(10**6, 5 * 10**6) > 0


def test_pardiso_falls_back_to_superlu_when_memory_is_short(monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    from jostle.analysis import _pardiso, expected_steps
    from jostle.induced import induce
    from jostle.strategy.tabular import uniform
    from jostle.tasks import grid

    if not _pardiso.available():
        pytest.skip("pypardiso not installed")
    from jostle.analysis import _topo

    # the NumPy engine's policy iteration (the compiled engine's over-relaxed sweeps answer
    # the grid without a factorisation: test_relaxed_sweeps)
    monkeypatch.setattr(_topo, "use_kernels", lambda ind: False)
    t = grid(150)  # 22500 states: above the size at which PARDISO is used
    ind = induce(t, uniform(t))
    ref = expected_steps(ind, adversary="worst", linear_solver="superlu")
    monkeypatch.setattr(_memory, "available_memory", lambda: 10**6)
    got = expected_steps(ind, adversary="worst")  # auto: PARDISO refused, SuperLU used
    assert got.start == pytest.approx(ref.start, rel=1e-9)
    with pytest.raises(StateLimitError, match="PARDISO factorisation of"):
        expected_steps(ind, adversary="worst", linear_solver="pardiso")


@pytest.mark.slow
def test_no_segfault_under_rlimit_as() -> None:
    # issue 12: under ulimit -v 1.5 GB the 10^6-state grid killed the process (exit 139)
    from jostle.analysis import _pardiso

    if not _pardiso.available():
        pytest.skip("pypardiso not installed")
    code = textwrap.dedent("""
        import resource
        from jostle.analysis import expected_steps
        from jostle.induced import induce
        from jostle.strategy.tabular import uniform
        from jostle.tasks import grid
        t = grid(1000)
        ind = induce(t, uniform(t))
        resource.setrlimit(resource.RLIMIT_AS, (int(1.5 * 2**30), resource.RLIM_INFINITY))
        try:
            r = expected_steps(ind, adversary="worst", linear_solver="pardiso")
            print(r.method.split(" ")[0], round(r.start, 3))
        except Exception as exc:
            print(type(exc).__name__)
    """)
    import os

    # the NumPy engine's policy iteration factorises with PARDISO: refused before MKL can fail
    env = dict(os.environ, JOSTLE_NO_JIT="1")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600, env=env)
    assert res.returncode == 0, (res.returncode, res.stderr[-500:])
    assert res.stdout.strip() == "StateLimitError"
    from jostle.analysis import _kernels

    if _kernels.available():
        # the compiled engine's over-relaxed sweeps need no factorisation: the value, within
        # the limit (3601.926 by policy iteration with PARDISO, no limit; docs/models.md)
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=600)
        assert res.returncode == 0, (res.returncode, res.stderr[-500:])
        assert res.stdout.strip() == "topological 3601.926"
