"""Whole runs from Python: :func:`run` and :class:`RunResult`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Dict, Optional, Union

import numpy as np

from ._errors import RunError
from ._phaseswarm import Scenario, run_recorded

PathLike = Union[str, "os.PathLike[str]"]


def _pandas(caller: str):
    """pandas, or an ImportError that says how to get it."""
    try:
        import pandas as pd  # noqa: PLC0415 (optional dependency)
    except ImportError as e:
        raise ImportError(
            f"{caller}(as_frame=True) needs pandas: pip install pandas "
            '(or pip install "./python[pandas]")'
        ) from e
    return pd


def _table(columns: Dict[str, np.ndarray], as_frame: bool = False, caller: str = "run") -> Any:
    """``columns`` as a numpy structured array, or as a pandas DataFrame with ``as_frame=True``."""
    if as_frame:
        return _pandas(caller).DataFrame(columns)
    n = len(next(iter(columns.values()))) if columns else 0
    out = np.empty(n, dtype=[(name, col.dtype) for name, col in columns.items()])
    for name, col in columns.items():
        out[name] = col
    return out


class RunResult:
    """The result of :func:`run`.

    Attributes:
        summary: dict with the keys and values of the CLI's ``summary.json``.
        series: ``series.csv`` as a numpy structured array (a pandas DataFrame when the run
            was made with ``as_frame=True``): t, min_pair_distance, min_obstacle_clearance,
            center_distance, mean_speed, followers_ahead, one row every ``output.every`` steps
            and at the last step.
        trajectories: ``trajectories.csv`` the same way (t, robot, role, x, y, vx, vy, phase,
            ux, uy, qp), or None when the run was made with ``trajectories=False``.
        positions: the recorded positions, an array of shape (frames, N, 2) in m (a property,
            like ``Simulation.positions``; RunError when the run was made with
            ``trajectories=False``).
        scenario: the :class:`Scenario` that was run.
        resolved_toml: the resolved scenario file (re-running it reproduces the run).
        out: the run directory written, or None.
    """

    def __init__(
        self,
        scenario: Scenario,
        raw: Dict[str, Any],
        out: Optional[Path],
        as_frame: bool = False,
    ):
        self.scenario = scenario
        self.summary: Dict[str, Any] = raw["summary"]
        self.resolved_toml: str = raw["resolved_toml"]
        self._series_columns: Dict[str, np.ndarray] = raw["series"]
        self._trajectory_columns: Optional[Dict[str, np.ndarray]] = raw.get("trajectories")
        self.series = _table(self._series_columns, as_frame)
        self.trajectories = (
            None
            if self._trajectory_columns is None
            else _table(self._trajectory_columns, as_frame)
        )
        self.out = out

    @property
    def positions(self) -> np.ndarray:
        """Recorded positions, an array of shape (frames, N, 2) in m."""
        if self._trajectory_columns is None:
            raise RunError("the run was made with trajectories=False: no positions were recorded")
        c = self._trajectory_columns
        n = self.summary["robots"]
        frames = len(c["x"]) // n
        return np.stack([c["x"], c["y"]], axis=1).reshape(frames, n, 2)

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"RunResult(scenario={s['scenario']!r}, method={s['method']!r}, seed={s['seed']}, "
            f"failure_mode={s['failure_mode']!r}, min_pair_distance={s['min_pair_distance']:.4f})"
        )


def run(
    scenario: Scenario,
    out: Optional[PathLike] = None,
    *,
    trajectories: bool = True,
    threads: int = 1,
    as_frame: bool = False,
    stop_when_decided: Optional[bool] = None,
    force: bool = False,
) -> RunResult:
    """Run ``scenario`` to its duration, as ``phaseswarm run`` does.

    ``stop_when_decided=True`` ends the run once the swarm has arrived and stayed (the check
    ``hold`` s after it entered the target) instead of at the duration, as
    ``phaseswarm run --stop-when-decided`` does: the verdict is the one the whole duration
    gives, every metric covers the simulated span (``summary["ended"]``,
    ``summary["simulated_s"]``). Default ``None``: as the scenario says (off unless its file sets
    ``stop_when_decided = true``); ``False`` runs the whole duration.

    ``trajectories=False`` records no trajectories (faster, less memory). ``threads`` worker
    threads step the robots (results are identical for any count; 1 by default, worth more only
    for thousands of robots). The tables ``series`` and ``trajectories`` are numpy structured
    arrays, or pandas DataFrames with ``as_frame=True`` (needs pandas). The GIL is released
    while the simulation runs; Ctrl-C raises ``KeyboardInterrupt``.

    With ``out``, the run directory is written there too, by the writer of ``phaseswarm run``
    (the same files, byte for byte, ``wall_clock_s`` aside: summary.json, series.csv,
    trajectories.csv, scenario.resolved.toml and the hidden marker .phaseswarm-output.json;
    files go through ``.NAME.partial`` and a rename, summary.json last), under the same
    output-directory policy as ``phaseswarm run --out``: a new or empty directory is used; one
    holding an earlier run of the same resolved scenario (by ``run`` or ``phaseswarm run``) is
    replaced whole; anything else is refused with :class:`RunError`, and left untouched.
    ``force=True`` (``--force``) replaces the directory whole, whatever it holds. A run stopped
    by Ctrl-C (KeyboardInterrupt) writes none of its files.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"run: expected a phaseswarm.Scenario, got {type(scenario).__name__}")
    if as_frame:
        _pandas("run")
    path = None if out is None else Path(out)
    raw = run_recorded(
        scenario,
        trajectories=trajectories,
        threads=threads,
        out=path,
        stop_when_decided=stop_when_decided,
        force=force,
    )
    return RunResult(scenario, raw, path, as_frame)
