"""phaseswarm.sweep: the CLI's sweep directory, resumable after KeyboardInterrupt."""

from __future__ import annotations

import os
import signal
import subprocess
import threading

import numpy as np
import pytest

import phaseswarm as ps
from phaseswarm import _phaseswarm

pytestmark = pytest.mark.skipif(
    not hasattr(_phaseswarm, "run_sweep"), reason="built without phaseswarm-runs"
)

SWEEP = """
version = 1
name = "gap-small"
scenario = "builtin:narrow-passage"
mode = "grid"
replicates = {replicates}
seed = 0
seeding = "per-replicate"

[fixed]
method = "cbf"
jitter = 0.1
duration = {duration}

[axes]
gap = [2.0, 2.5]
"""


def sweep_file(tmp_path, replicates=2, duration=20.0):
    p = tmp_path / "gap.toml"
    p.write_text(SWEEP.format(replicates=replicates, duration=duration), encoding="utf-8")
    return p


def test_sweep_matches_the_cli(cli, tmp_path):
    path = sweep_file(tmp_path)
    res = ps.sweep(path, out=tmp_path / "py", jobs=2, progress=False)
    assert (res.ran, res.skipped, res.errors) == (4, 0, 0)
    assert len(res.runs) == 4 and len(res.summary) == 2
    subprocess.run(
        [str(cli), "sweep", str(path), "--out", str(tmp_path / "cli"), "--jobs", "2"],
        check=True,
        capture_output=True,
    )
    for name in ("summary.csv", "sweep.resolved.toml"):
        assert (tmp_path / "py" / name).read_text() == (tmp_path / "cli" / name).read_text(), name
    # runs.csv: the same rows but for the wall-clock column.
    py_runs, cli_runs = ps.read_table(tmp_path / "py" / "runs.csv"), ps.read_table(tmp_path / "cli" / "runs.csv")
    names = [n for n in (py_runs.dtype.names if isinstance(py_runs, np.ndarray) else py_runs.columns) if "wall" not in n]
    for n in names:
        assert list(py_runs[n]) == list(cli_runs[n]) or np.allclose(py_runs[n], cli_runs[n], equal_nan=True), n
    # Run again: everything is found done.
    again = ps.sweep(path, out=tmp_path / "py", jobs=2, progress=False)
    assert (again.ran, again.skipped) == (0, 4)


def test_a_bad_sweep_file_is_a_scenario_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(SWEEP.format(replicates=2, duration=20.0).replace("mode = \"grid\"", "mode = \"grd\""))
    with pytest.raises(ps.ScenarioError, match=r"bad\.toml:\d+"):
        ps.sweep(p, out=tmp_path / "out", progress=False)


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to self")
def test_ctrl_c_stops_a_sweep_and_it_resumes(tmp_path):
    path = sweep_file(tmp_path, replicates=30, duration=100.0)
    out = tmp_path / "out"
    t = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    t.start()
    with pytest.raises(KeyboardInterrupt):
        ps.sweep(path, out=out, jobs=1, progress=False)
    t.join()
    done = ps.read_table(out / "runs.csv")
    assert 0 < len(done) < 60, "stopped part-way, the finished runs recorded"
    res = ps.sweep(path, out=out, jobs=2, progress=False)
    assert res.skipped == len(done) and res.ran == 60 - len(done)
    assert len(res.runs) == 60
