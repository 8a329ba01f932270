"""The example scripts run (shortened) and print their numbers; figures when matplotlib is there."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
HAVE_MPL = importlib.util.find_spec("matplotlib") is not None


@pytest.mark.parametrize(
    "script,args,expect",
    [
        ("fig9.py", ["--duration", "30"], "cbf-cos"),
        ("custom_nominal.py", ["--steps", "300"], "min pair distance"),
        ("sweep_gap.py", ["--seeds", "1", "--jobs", "2"], "Wilson"),
    ],
)
def test_example_runs(tmp_path, script, args, expect):
    out = tmp_path / "figure.png"
    p = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args, "--out", str(out)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert expect in p.stdout
    if HAVE_MPL:
        assert out.stat().st_size > 1000
    else:
        assert "matplotlib is not installed" in p.stdout and not out.exists()
