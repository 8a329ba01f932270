"""RunResult's tables: numpy structured arrays by default, pandas DataFrames with as_frame=True."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

import phaseswarm as ps

SERIES = ["t", "min_pair_distance", "min_obstacle_clearance", "center_distance", "mean_speed", "followers_ahead"]
TRAJ = ["t", "robot", "role", "x", "y", "vx", "vy", "phase", "ux", "uy", "qp"]
HAVE_PANDAS = importlib.util.find_spec("pandas") is not None


def test_tables_have_the_csv_columns_and_types():
    sc = ps.narrow_passage().with_duration(4.0)
    res = ps.run(sc)
    n = sc.n_robots
    rows = sc.steps // 10 + 1
    # The same type whether pandas is installed or not.
    assert isinstance(res.series, np.ndarray) and res.series.dtype.names == tuple(SERIES)
    assert res.trajectories.dtype.names == tuple(TRAJ)
    assert res.series["followers_ahead"].dtype == np.int64
    assert len(res.series) == rows and len(res.trajectories) == rows * n
    # positions is a property, like Simulation.positions.
    assert res.positions.shape == (rows, n, 2)
    np.testing.assert_array_equal(res.positions[0], sc.positions)
    no_traj = ps.run(sc, trajectories=False)
    assert no_traj.trajectories is None
    with pytest.raises(ps.RunError, match="trajectories=False"):
        no_traj.positions


@pytest.mark.skipif(not HAVE_PANDAS, reason="pandas is not installed")
def test_as_frame_gives_dataframes_with_the_same_values():
    import pandas as pd

    sc = ps.narrow_passage().with_duration(4.0)
    arr, df = ps.run(sc), ps.run(sc, as_frame=True)
    assert isinstance(df.series, pd.DataFrame) and isinstance(df.trajectories, pd.DataFrame)
    assert list(df.series.columns) == SERIES and list(df.trajectories.columns) == TRAJ
    np.testing.assert_array_equal(df.series["center_distance"].to_numpy(), arr.series["center_distance"])
    assert df.series["followers_ahead"].dtype == np.int64
    assert df.positions.shape == arr.positions.shape


@pytest.mark.skipif(HAVE_PANDAS, reason="pandas is installed")
def test_as_frame_without_pandas_says_how_to_get_it():
    with pytest.raises(ImportError, match="needs pandas"):
        ps.run(ps.narrow_passage().with_duration(1.0), as_frame=True)
