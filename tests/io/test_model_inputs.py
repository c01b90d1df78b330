"""Model files (DRN, PRISM explicit) from regular files only: a FIFO or a device never blocks.

The readers stream their input, so they do not go through :func:`jostle.io.files.read_input`
(whose size cap is for documents); they make the same check first: the file is opened non-blocking
and refused by ``fstat`` unless it is a regular file, with a one-line
:class:`~jostle.errors.ModelValidationError` naming it.
"""

from __future__ import annotations

import os
import shutil
import threading
from collections.abc import Callable
from pathlib import Path

import pytest

from jostle.errors import ModelValidationError
from jostle.io import load_model, read_drn, read_prism

DATA = Path(__file__).resolve().parents[1] / "data" / "models"

needs_fifo = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")


def _in_thread(fn: Callable[[], object], timeout: float = 5.0) -> BaseException | None:
    """Run ``fn`` in a daemon thread; fail the test if it blocks past ``timeout``."""
    out: list[BaseException | None] = []

    def target() -> None:
        try:
            fn()
            out.append(None)
        except BaseException as exc:
            out.append(exc)

    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(timeout)
    assert out, f"blocked for more than {timeout} s"
    return out[0]


def _refused(fn: Callable[[], object], path: Path | str, kind: str) -> None:
    exc = _in_thread(fn)
    assert isinstance(exc, ModelValidationError), exc
    assert str(exc) == f"model file {str(path)!r}: is {kind}; expected a regular file"
    assert "\n" not in str(exc)


@needs_fifo
@pytest.mark.parametrize("reader", ["read_drn", "load_model"])
def test_fifo_as_drn(tmp_path: Path, reader: str) -> None:
    fifo = tmp_path / "m.drn"
    os.mkfifo(fifo)
    fn = {"read_drn": read_drn, "load_model": load_model}[reader]
    _refused(lambda: fn(fifo, goal="goal"), fifo, "a FIFO")


@needs_fifo
@pytest.mark.parametrize("reader", ["read_prism", "load_model"])
def test_fifo_as_tra(tmp_path: Path, reader: str) -> None:
    fifo = tmp_path / "m.tra"
    os.mkfifo(fifo)
    fn = {"read_prism": read_prism, "load_model": load_model}[reader]
    _refused(lambda: fn(fifo, goal="goal"), fifo, "a FIFO")


@needs_fifo
@pytest.mark.parametrize("sibling", [".lab", ".sta", ".srew", ".trew"])
def test_fifo_as_prism_sibling(tmp_path: Path, sibling: str) -> None:
    """A valid ``.tra`` whose label, state or reward file is a FIFO: refused, naming that file."""
    for f in DATA.glob("small.*"):
        if f.suffix in (".tra", ".lab", ".sta", ".srew", ".trew") and f.suffix != sibling:
            shutil.copy(f, tmp_path / f.name)
    fifo = tmp_path / f"small{sibling}"
    os.mkfifo(fifo)
    _refused(lambda: read_prism(tmp_path / "small.tra", goal="goal"), fifo, "a FIFO")


def test_the_siblings_copied_above_are_read(tmp_path: Path) -> None:
    """The copies of ``test_fifo_as_prism_sibling`` make a readable model (so the FIFO is the cause)."""
    for f in DATA.glob("small.*"):
        shutil.copy(f, tmp_path / f.name)
    m = read_prism(tmp_path / "small.tra", goal="goal")
    ref = read_prism(DATA / "small.tra", goal="goal")
    assert m.n_states == ref.n_states == 5 and m.n_choices == ref.n_choices
    assert set(m.state_rewards) == set(ref.state_rewards) and m.state_rewards


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
@pytest.mark.parametrize("reader", [read_drn, read_prism])
def test_dev_zero_refused(reader: Callable[..., object]) -> None:
    _refused(lambda: reader("/dev/zero", goal="goal"), "/dev/zero", "a device")


def test_directory_refused(tmp_path: Path) -> None:
    d = tmp_path / "m.drn"
    d.mkdir()
    _refused(lambda: load_model(d, goal="goal"), d, "a directory")


def test_missing_file_one_line(tmp_path: Path) -> None:
    p = tmp_path / "none.drn"
    with pytest.raises(ModelValidationError) as info:
        read_drn(p, goal="goal")
    assert str(info.value) == (f"model file {str(p)!r}: cannot be read (No such file or "
                               "directory)")


@needs_fifo
def test_cli_fifo_model_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from jostle.cli import main

    fifo = tmp_path / "m.drn"
    os.mkfifo(fifo)
    status: list[int] = []
    assert _in_thread(lambda: status.append(main(["analyze", str(fifo), "--goal", "goal"]))) is None
    assert status == [1]
    err = capsys.readouterr().err.strip()
    assert "is a FIFO; expected a regular file" in err and len(err.splitlines()) == 1
