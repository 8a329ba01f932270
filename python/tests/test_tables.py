"""RunResult's tables: pandas DataFrames when pandas is installed, numpy structured arrays otherwise."""

from __future__ import annotations

import importlib.util

import numpy as np

import phaseswarm as ps

SERIES = ["t", "min_pair_distance", "min_obstacle_clearance", "center_distance", "mean_speed", "followers_ahead"]
TRAJ = ["t", "robot", "role", "x", "y", "vx", "vy", "phase", "ux", "uy", "qp"]


def test_tables_have_the_csv_columns_and_types():
    sc = ps.narrow_passage().with_duration(4.0)
    res = ps.run(sc)
    n = sc.n_robots
    rows = sc.steps // 10 + 1
    if importlib.util.find_spec("pandas") is not None:
        import pandas as pd

        assert isinstance(res.series, pd.DataFrame) and isinstance(res.trajectories, pd.DataFrame)
        assert list(res.series.columns) == SERIES and list(res.trajectories.columns) == TRAJ
        assert res.series["followers_ahead"].dtype == np.int64
    else:
        assert isinstance(res.series, np.ndarray) and res.series.dtype.names == tuple(SERIES)
        assert res.trajectories.dtype.names == tuple(TRAJ)
        assert res.series["followers_ahead"].dtype == np.int64
    assert len(res.series) == rows and len(res.trajectories) == rows * n
    assert res.positions().shape == (rows, n, 2)
    np.testing.assert_array_equal(res.positions()[0], sc.positions)
    assert ps.run(sc, trajectories=False).trajectories is None
