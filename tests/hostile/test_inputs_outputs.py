"""Inputs from regular files only, with a cap; outputs checked first, with the umask (issue 12)."""

from __future__ import annotations

import json
import os
import re
import stat
import threading
import time
from pathlib import Path

import pytest

import jostle.tasks
from jostle._atomic import atomic_write_text
from jostle.commands._common import check_output_path
from jostle.errors import ParameterError, TaskFileError
from jostle.io.files import load_task, read_document, read_input, save_task


def _in_thread(fn: object, timeout: float = 5.0) -> BaseException | None:
    """Run ``fn`` in a daemon thread; fail the test if it blocks past ``timeout``."""
    out: list[BaseException | None] = []

    def target() -> None:
        try:
            fn()  # type: ignore[operator]
            out.append(None)
        except BaseException as exc:
            out.append(exc)

    th = threading.Thread(target=target, daemon=True)
    th.start()
    th.join(timeout)
    assert out, f"blocked for more than {timeout} s"
    return out[0]


def test_fifo_as_task_file_does_not_block(tmp_path: Path) -> None:
    fifo = tmp_path / "task.toml"
    os.mkfifo(fifo)
    exc = _in_thread(lambda: load_task(fifo))
    assert isinstance(exc, TaskFileError)
    assert str(exc) == f"{fifo}: is a FIFO; expected a regular input file"


@pytest.mark.parametrize(("path", "kind"), [("/dev/zero", "a device"), ("/dev/null", "a device")])
def test_devices_refused(path: str, kind: str) -> None:
    exc = _in_thread(lambda: read_input(path))
    assert isinstance(exc, TaskFileError) and f"is {kind}" in str(exc)


def test_directory_refused(tmp_path: Path) -> None:
    d = tmp_path / "dir.json"
    d.mkdir()
    with pytest.raises(TaskFileError, match=re.escape(f"{d}: is a directory")):
        read_document(d)


def test_size_cap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    f = tmp_path / "big.json"
    f.write_text("{" + " " * 5000 + "}")
    monkeypatch.setenv("JOSTLE_MAX_INPUT_BYTES", "1000")
    with pytest.raises(TaskFileError, match="5002 bytes; input files are limited to 1000 bytes"):
        read_document(f)
    monkeypatch.delenv("JOSTLE_MAX_INPUT_BYTES")
    assert read_document(f) == {}


def test_json_integer_over_4300_digits(tmp_path: Path) -> None:
    f = tmp_path / "t.json"
    f.write_text('{"format": ' + "9" * 5000 + "}")
    with pytest.raises(TaskFileError, match="integer of 5000 digits; at most 100"):
        read_document(f)


def test_toml_integer_over_4300_digits(tmp_path: Path) -> None:
    f = tmp_path / "t.toml"
    f.write_text("x = " + "9" * 5000 + "\n")
    with pytest.raises(TaskFileError):
        read_document(f)


def test_json_nan_constant_refused(tmp_path: Path) -> None:
    f = tmp_path / "t.json"
    f.write_text('{"x": NaN}')
    with pytest.raises(TaskFileError, match="NaN is not a JSON value"):
        read_document(f)


# --- outputs ---------------------------------------------------------------------------------

def test_output_checks(tmp_path: Path) -> None:
    afile = tmp_path / "afile"
    afile.write_text("")
    adir = tmp_path / "adir"
    adir.mkdir()
    with pytest.raises(ParameterError, match="is a directory; expected a file path"):
        check_output_path(adir, "-o", kind="file")
    with pytest.raises(ParameterError, match="is a file; expected a directory"):
        check_output_path(afile, "--out", kind="dir")
    with pytest.raises(ParameterError, match=re.escape(f"{afile}' is not a directory")):
        check_output_path(afile / "x.png", "--plot", kind="file")
    with pytest.raises(ParameterError, match=re.escape(f"{afile}' is not a directory")):
        check_output_path(afile / "sub" / "deeper", "--store", kind="dir")
    check_output_path(adir / "new" / "x.png", "--plot", kind="file")  # parents are created later
    check_output_path(adir / "new", "--store", kind="dir")
    assert sorted(os.listdir(adir)) == []  # the probe leaves nothing behind


def test_unwritable_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # a read-only or immutable folder: creating the probe fails (simulated, as root may write)
    import tempfile

    def refuse(*args: object, **kwargs: object) -> None:
        raise PermissionError(13, "Permission denied", str(tmp_path))

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(ParameterError, match=r"cannot write there .*Permission denied"):
        check_output_path(tmp_path / "x.prism", "-o")


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_outputs_follow_the_umask(tmp_path: Path, mask: int) -> None:
    old = os.umask(mask)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        save_task(jostle.tasks.three_state(), tmp_path / "t.json")
    finally:
        os.umask(old)
    for f in ("a.txt", "t.json"):
        assert stat.S_IMODE((tmp_path / f).stat().st_mode) == 0o666 & ~mask


def test_cli_output_checked_before_computing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    from jostle.cli import main
    from jostle.io import export

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the export ran before its output path was checked")

    monkeypatch.setattr(export, "write_prism", never)
    task = tmp_path / "t.json"
    save_task(jostle.tasks.three_state(), task)
    (tmp_path / "out").mkdir()
    assert main(["export", str(task), "--to", "prism", "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err == f"jostle: error: --output='{tmp_path / 'out'}': is a directory; expected a " \
                  "file path\n"


def test_cli_os_error_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    # a disk that fills up during the write: the probe passed, the write fails
    from jostle import _atomic
    from jostle.cli import main

    task = tmp_path / "t.json"
    save_task(jostle.tasks.three_state(), task)

    real = _atomic.os.fsync

    def full(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(_atomic.os, "fsync", full)
    try:
        rc = main(["export", str(task), "--to", "dot", "-o", str(tmp_path / "x.dot")])
    finally:
        monkeypatch.setattr(_atomic.os, "fsync", real)
    assert rc == 1
    err = capsys.readouterr().err
    assert err == "jostle: error: No space left on device\n"
    assert not list(tmp_path.glob(".x.dot.*"))  # no temporary left behind


def test_corrupt_sweep_manifest(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from jostle.cli import main

    store = tmp_path / "store"
    store.mkdir()
    (store / "sweep.json").write_text("{not json")
    t0 = time.perf_counter()
    rc = main(["plane", "sweep", "--goal-radii", "1", "--starts", "3", "--trials", "10",
               "--horizon", "100", "--store", str(store)])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1 and "Traceback" not in err
    assert "sweep.json" in err
    assert time.perf_counter() - t0 < 20


def test_json_output_of_escaped_names(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a state name carrying escape sequences: the text output shows it escaped
    from jostle.cli import main

    d = {"format": "jostle-task/1", "name": "evil\x1b]0;owned\x07", "states": ["s\x1b[2J", "G"],
         "goal": ["G"], "actions": {"go": {"s\x1b[2J": "G"}}}
    f = tmp_path / "t.json"
    f.write_text(json.dumps(d))
    assert main(["analyze", str(f)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out
    assert "s\\x1b[2J" in out and "evil\\x1b]0;owned\\x07" in out
    # an unknown name in an error is escaped too
    d["goal"] = ["\x1b]0;x\x07"]
    f.write_text(json.dumps(d))
    assert main(["analyze", str(f)]) == 1
    err = capsys.readouterr().err
    assert "\x1b" not in err and err.count("\n") == 1
