"""Sweeps and studies: :func:`sweep`, :func:`study`, :class:`SweepResult`.

Run by phaseswarm-runs' executor (the one ``phaseswarm sweep`` uses), so the output directory is
the CLI's: ``runs.csv``, ``summary.csv`` (rates with 95 % Wilson intervals), ``configs/``,
``sweep.resolved.toml``; an interrupted sweep (Ctrl-C -> KeyboardInterrupt) resumes when run
again with the same arguments.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import _phaseswarm
from ._errors import RunError
from ._run import _pandas

PathLike = Union[str, "os.PathLike[str]"]


def _column(values: List[str]) -> np.ndarray:
    """A numpy column: int64 or float64 when every non-empty cell parses (empty -> NaN), else str."""
    try:
        if all(v.lstrip("-").isdigit() for v in values):
            return np.array([int(v) for v in values], dtype=np.int64)
    except ValueError:
        pass
    try:
        return np.array([float(v) if v != "" else np.nan for v in values], dtype=np.float64)
    except ValueError:
        return np.array(values, dtype=str)


def read_table(path: PathLike, as_frame: bool = False) -> Any:
    """A CSV file of a sweep directory as a numpy structured array (int64, float64 or str
    columns; empty numeric cells are NaN), or as a pandas DataFrame with ``as_frame=True``."""
    if as_frame:
        return _pandas("read_table").read_csv(path, keep_default_na=True)
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {name: _column([r[i] if i < len(r) else "" for r in body]) for i, name in enumerate(header)}
    out = np.empty(len(body), dtype=[(name, c.dtype) for name, c in cols.items()])
    for name, c in cols.items():
        out[name] = c
    return out


class SweepResult:
    """One sweep run (or resumed) into ``out``.

    Attributes:
        name: the sweep's name.
        out: its output directory.
        runs: ``runs.csv`` (one row per run) as a numpy structured array (a pandas DataFrame
            with ``as_frame=True``; see :func:`read_table`).
        summary: ``summary.csv`` (one row per configuration: success and other rates with
            Wilson 95 % intervals, success-time quartiles, ...).
        ran, skipped, errors: runs done by this call, found done already, that could not start.
        seconds: time spent running in this call.
    """

    def __init__(self, done: Dict[str, Any], as_frame: bool = False):
        self.name: str = done["name"]
        self.out = Path(done["out"])
        self.ran: int = done["ran"]
        self.skipped: int = done["skipped"]
        self.errors: int = done["errors"]
        self.seconds: float = done["seconds"]
        self.runs = read_table(done["runs_csv"], as_frame)
        self.summary = read_table(done["summary_csv"], as_frame)

    def __repr__(self) -> str:
        return (
            f"SweepResult(name={self.name!r}, out={str(self.out)!r}, runs={len(self.runs)}, "
            f"ran={self.ran}, skipped={self.skipped})"
        )


def _engine(name: str):
    f = getattr(_phaseswarm, name, None)
    if f is None:
        raise RunError(
            "sweeps need the phaseswarm-runs library, which this build of phaseswarm does not have"
        )
    return f


def sweep(
    path: PathLike,
    out: Optional[PathLike] = None,
    jobs: Optional[int] = None,
    progress: bool = True,
    *,
    replicates: Optional[int] = None,
    as_frame: bool = False,
    stop_when_decided: Optional[bool] = None,
) -> SweepResult:
    """Run the sweep file ``path`` as ``phaseswarm sweep`` does, into ``out`` (default
    ``out/sweeps/NAME``) on ``jobs`` threads (default: all cores), resuming what ``out`` holds.

    ``progress`` draws a one-line run counter on stderr. Ctrl-C raises KeyboardInterrupt after
    the runs under way are recorded; calling ``sweep`` again resumes. Errors in the sweep file
    raise ScenarioError (file, line, key); an unusable output directory RunError.
    ``as_frame=True`` gives the tables as pandas DataFrames instead of numpy structured arrays.
    ``stop_when_decided`` replaces the sweep file's (default there: on, each run ends once it
    has arrived and stayed; ``False`` runs every run to its duration, ``--full-duration``).
    """
    if as_frame:
        _pandas("sweep")
    done = _engine("run_sweep")(
        Path(path),
        None if out is None else Path(out),
        jobs,
        replicates,
        progress,
        stop_when_decided,
    )
    return SweepResult(done, as_frame)


def study(
    name: str,
    out: PathLike,
    jobs: Optional[int] = None,
    progress: bool = True,
    *,
    replicates: Optional[int] = None,
    as_frame: bool = False,
    stop_when_decided: Optional[bool] = None,
) -> Dict[str, SweepResult]:
    """Run the study ``name`` into ``out``, as ``phaseswarm study`` does, each sweep in
    ``out/SWEEP``; returns the sweeps by name. The studies (lists of sweep files under
    ``studies/``; ``phaseswarm study --help`` gives their run counts and times):

    - ``paper``: the paper's three methods and their parameters (4,600 runs);
    - ``robust``: every method, the robust ones included, over gaps, swarm sizes, leader speeds
      and the obstacle courses (18,200 runs);
    - ``faults``: each fault model against six methods (34,800 runs).

    Resumable like :func:`sweep`; ``replicates`` replaces the files' replicates per
    configuration (e.g. 2 for a quick trial); ``as_frame`` as in :func:`sweep`; runs end once
    they have arrived and stayed unless ``stop_when_decided=False`` (``--full-duration``)."""
    if as_frame:
        _pandas("study")
    done = _engine("run_study")(name, Path(out), jobs, replicates, progress, stop_when_decided)
    return {d["name"]: SweepResult(d, as_frame) for d in done}
