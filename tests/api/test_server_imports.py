"""The server carries only what it runs: the libraries that fit a model (scikit-learn, SciPy)
load in the fit worker, never in the server, whose resident memory they would add to by about
100 MB (benchmarks/fit_scale.py reports the server's peak); the codec (PyAV), Arrow and
Foxglove's writer, about 60 MB more, load in the video encoder's process or with the first
export, not at start."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("sklearn", "scipy", "av", "pyarrow", "foxglove")


def test_the_server_and_its_command_line_import_no_fitting_codec_or_export_library():
    code = (
        "import sys, app.cli, app.main\n"
        f"print(' '.join(sorted(m for m in {HEAVY!r} if m in sys.modules)))"
    )
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env, cwd=ROOT
    )
    assert done.stdout.strip() == ""
