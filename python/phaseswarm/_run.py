"""Whole runs from Python: :func:`run` and :class:`RunResult`."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Dict, Optional, Union

import numpy as np

from ._errors import RunError
from ._phaseswarm import Scenario, run_recorded

PathLike = Union[str, "os.PathLike[str]"]


def _table(columns: Dict[str, np.ndarray]) -> Any:
    """A pandas DataFrame of ``columns`` when pandas is installed, else a numpy structured array."""
    try:
        import pandas as pd  # noqa: PLC0415 (optional dependency)
    except ImportError:
        pd = None
    if pd is not None:
        return pd.DataFrame(columns)
    n = len(next(iter(columns.values()))) if columns else 0
    out = np.empty(n, dtype=[(name, col.dtype) for name, col in columns.items()])
    for name, col in columns.items():
        out[name] = col
    return out


class RunResult:
    """The result of :func:`run`.

    Attributes:
        summary: dict with the keys and values of the CLI's ``summary.json``.
        series: ``series.csv`` as a pandas DataFrame (numpy structured array without pandas):
            t, min_pair_distance, min_obstacle_clearance, center_distance, mean_speed,
            followers_ahead, one row every ``output.every`` steps and at the last step.
        trajectories: ``trajectories.csv`` the same way (t, robot, role, x, y, vx, vy, phase,
            ux, uy, qp), or None when the run was made with ``trajectories=False``.
        scenario: the :class:`Scenario` that was run.
        resolved_toml: the resolved scenario file (re-running it reproduces the run).
        out: the run directory written, or None.
    """

    def __init__(self, scenario: Scenario, raw: Dict[str, Any], out: Optional[Path]):
        self.scenario = scenario
        self.summary: Dict[str, Any] = raw["summary"]
        self.resolved_toml: str = raw["resolved_toml"]
        self._series_columns: Dict[str, np.ndarray] = raw["series"]
        self._trajectory_columns: Optional[Dict[str, np.ndarray]] = raw.get("trajectories")
        self.series = _table(self._series_columns)
        self.trajectories = (
            None if self._trajectory_columns is None else _table(self._trajectory_columns)
        )
        self.out = out

    def positions(self) -> np.ndarray:
        """Recorded positions as an array of shape (frames, N, 2)."""
        if self._trajectory_columns is None:
            raise RunError("the run was made with trajectories=False")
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


def _csv_cell(v: Any) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def _write_csv(path: Path, columns: Dict[str, np.ndarray]) -> None:
    names = list(columns)
    cols = [columns[k].tolist() for k in names]
    tmp = path.with_name(f".{path.name}.partial")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(",".join(names) + "\n")
        for row in zip(*cols):
            f.write(",".join(_csv_cell(v) for v in row) + "\n")
    os.replace(tmp, path)


def _write_dir(out: Path, result: RunResult) -> None:
    out.mkdir(parents=True, exist_ok=True)
    files = {"summary.json": json.dumps(result.summary, indent=2) + "\n",
             "scenario.resolved.toml": result.resolved_toml}
    for name, text in files.items():
        tmp = out / f".{name}.partial"
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out / name)
    _write_csv(out / "series.csv", result._series_columns)
    if result._trajectory_columns is not None:
        _write_csv(out / "trajectories.csv", result._trajectory_columns)


def run(
    scenario: Scenario,
    out: Optional[PathLike] = None,
    *,
    trajectories: bool = True,
    threads: int = 1,
) -> RunResult:
    """Run ``scenario`` to its duration, as ``phaseswarm run`` does.

    The GIL is released while the simulation runs; Ctrl-C raises ``KeyboardInterrupt``.
    With ``out``, the run directory is written there too (summary.json, series.csv,
    trajectories.csv, scenario.resolved.toml).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"run: expected a phaseswarm.Scenario, got {type(scenario).__name__}")
    raw = run_recorded(scenario, trajectories=trajectories, threads=threads)
    path = None if out is None else Path(out)
    result = RunResult(scenario, raw, path)
    if path is not None:
        _write_dir(path, result)
    return result
