"""phaseswarm.run gives what `phaseswarm run` writes, value for value, for the same inputs."""

from __future__ import annotations

import csv
import json
import math
import subprocess

import numpy as np
import pytest

import phaseswarm as ps

CASES = [
    # (method, seed, jitter, params)
    ("cbf-cos", 0, 0.0, {}),
    ("cbf", 3, 0.1, {"gamma": 3.0}),
    ("cbf-robust", 2, 0.05, {}),
]


def cli_run(cli, out, scenario_file=None, method=None, seed=None, jitter=None, params=None):
    cmd = [str(cli), "run", "--out", str(out), "--threads", "1"]
    if scenario_file is not None:
        cmd.insert(2, str(scenario_file))
    if method is not None:
        cmd += ["--method", method]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    if jitter is not None:
        cmd += ["--jitter", str(jitter)]
    for k, v in (params or {}).items():
        cmd += ["--set", f"{k}={v}"]
    subprocess.run(cmd, check=True, capture_output=True)
    with open(out / "summary.json", encoding="utf-8") as f:
        return json.load(f)


def same(a, b):
    """Equal, with NaN == NaN (JSON null stays None on both sides)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def assert_same_summary(py_summary, cli_summary):
    assert list(py_summary) == list(cli_summary), "same keys in the same order"
    for k in cli_summary:
        if k == "wall_clock_s":
            continue
        assert same(py_summary[k], cli_summary[k]), f"{k}: {py_summary[k]!r} != {cli_summary[k]!r}"


def read_csv_columns(path):
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: [r[i] for r in body] for i, name in enumerate(header)}


@pytest.mark.parametrize("method,seed,jitter,params", CASES)
def test_summary_and_series_match_the_cli(cli, tmp_path, method, seed, jitter, params):
    sc = ps.narrow_passage().with_method(method).with_seed(seed).with_jitter(jitter)
    if params:
        sc = sc.with_params(**params)
    res = ps.run(sc)
    cli_summary = cli_run(cli, tmp_path / "cli", method=method, seed=seed, jitter=jitter, params=params)
    assert_same_summary(res.summary, cli_summary)

    # series.csv: every value, bit for bit (shortest round-trip digits parse back exactly).
    cols = read_csv_columns(tmp_path / "cli" / "series.csv")
    series = res._series_columns
    assert list(series) == list(cols)
    for name, values in cols.items():
        np.testing.assert_array_equal(series[name], np.array(values, dtype=series[name].dtype))
    # trajectories.csv: same rows, same positions.
    traj = read_csv_columns(tmp_path / "cli" / "trajectories.csv")
    t = res._trajectory_columns
    assert len(t["x"]) == len(traj["x"])
    np.testing.assert_array_equal(t["x"], np.array(traj["x"], dtype=float))
    np.testing.assert_array_equal(t["uy"], np.array(traj["uy"], dtype=float))
    assert list(t["qp"]) == traj["qp"] and list(t["role"]) == traj["role"]


def test_a_scenario_file_written_by_to_toml_runs_the_same(cli, tmp_path):
    sc = ps.narrow_passage().with_method("cbf").with_seed(5).with_jitter(0.1)
    path = tmp_path / "resolved.toml"
    path.write_text(sc.to_toml(), encoding="utf-8")
    back = ps.load_scenario(path)
    assert back == sc
    assert ps.load_scenario(str(path)) == sc
    cli_summary = cli_run(cli, tmp_path / "cli", scenario_file=path)
    assert_same_summary(ps.run(back).summary, cli_summary)


def test_run_writes_the_clis_run_directory(cli, tmp_path):
    sc = ps.narrow_passage().with_method("cbf").with_seed(2).with_jitter(0.1)
    res = ps.run(sc, out=tmp_path / "py")
    cli_run(cli, tmp_path / "cli", method="cbf", seed=2, jitter=0.1)
    for name in ("series.csv", "trajectories.csv", "scenario.resolved.toml"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name

    def without_wall_clock(p):
        return [l for l in p.read_text().splitlines() if '"wall_clock_s"' not in l]

    assert without_wall_clock(tmp_path / "py" / "summary.json") == without_wall_clock(tmp_path / "cli" / "summary.json")
    with open(tmp_path / "py" / "summary.json", encoding="utf-8") as f:
        assert json.load(f) == res.summary
    assert ps.load_scenario(tmp_path / "py" / "scenario.resolved.toml") == sc
    assert not list((tmp_path / "py").glob(".*partial"))
    # The same files (the hidden marker too, byte for byte), the same keys, the same headers.
    names = sorted(p.name for p in (tmp_path / "py").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == [
        ".phaseswarm-output.json",
        "scenario.resolved.toml",
        "series.csv",
        "summary.json",
        "trajectories.csv",
    ]
    marker = ".phaseswarm-output.json"
    assert (tmp_path / "py" / marker).read_bytes() == (tmp_path / "cli" / marker).read_bytes()
    with open(tmp_path / "cli" / "summary.json", encoding="utf-8") as f:
        assert list(res.summary) == list(json.load(f))
    for name in ("series.csv", "trajectories.csv"):
        header = (tmp_path / "cli" / name).read_text().splitlines()[0]
        assert (tmp_path / "py" / name).read_text().splitlines()[0] == header
    # Without trajectories: no trajectories.csv (the same scenario's directory is replaced whole).
    ps.run(sc, out=tmp_path / "py", trajectories=False)
    assert not (tmp_path / "py" / "trajectories.csv").exists()


def test_run_out_applies_the_clis_directory_policy(cli, tmp_path):
    sc = ps.narrow_passage().with_method("cbf").with_seed(2).with_duration(5.0)
    cli_args = ["--method", "cbf", "--seed", "2", "--set", "duration=5"]

    def cli_code(out, *extra):
        cmd = [str(cli), "run", "--out", str(out), "--threads", "1", *cli_args, *extra]
        return subprocess.run(cmd, capture_output=True).returncode

    # A directory holding files phaseswarm did not write: refused by both, left untouched.
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me", encoding="utf-8")
    with pytest.raises(ps.RunError, match="notes.txt") as err:
        ps.run(sc, out=mine)
    assert "--force" in str(err.value)
    assert isinstance(err.value, ps.PhaseswarmError)
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    assert cli_code(mine) == 2
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    # A file where the directory should be.
    a_file = tmp_path / "a-file"
    a_file.write_text("x", encoding="utf-8")
    with pytest.raises(ps.RunError, match="a file of that name exists"):
        ps.run(sc, out=a_file)
    assert a_file.read_text(encoding="utf-8") == "x"

    # The same scenario's run directory, by either: replaced whole; another scenario's: refused.
    ours = tmp_path / "ours"
    assert cli_code(ours) == 0
    (ours / "stale.txt").write_text("from before", encoding="utf-8")
    ps.run(sc, out=ours)
    assert not (ours / "stale.txt").exists()
    assert cli_code(ours) == 0
    with pytest.raises(ps.RunError, match="different inputs"):
        ps.run(sc.with_seed(3), out=ours)
    assert (ours / "summary.json").exists()

    # force=True (--force): replaced whole, whatever it held.
    res = ps.run(sc, out=mine, force=True)
    assert not (mine / "notes.txt").exists()
    assert res.out == mine
    with open(mine / "summary.json", encoding="utf-8") as f:
        assert json.load(f) == res.summary
