"""``import jostle`` is quiet and imports no optional dependency (design §2.8)."""

from __future__ import annotations

import subprocess
import sys

CODE = ("import jostle; import sys; print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('matplotlib','dask','shapely','gymnasium','distributed')))")


def test_import_jostle_loads_no_optional_dependency() -> None:
    out = subprocess.run([sys.executable, "-Werror", "-c", CODE], capture_output=True, text=True,
                         timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
    assert out.stderr == ""


def test_import_core_modules_loads_no_optional_dependency() -> None:
    # the modules the foundation is built from, imported together
    code = ("import jostle.model, jostle.strategy, jostle.induced, jostle.io, jostle.tasks, "
            "jostle.analysis.expected, jostle.analysis.qualitative, jostle.analysis._reference, "
            "jostle.cli; " + CODE.split("; ", 1)[1])
    out = subprocess.run([sys.executable, "-Werror", "-c", code], capture_output=True, text=True,
                         timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
