"""Ctrl-C during a long call raises KeyboardInterrupt and leaves a usable state."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

import phaseswarm as ps


def interrupt_soon(delay: float = 0.3) -> threading.Timer:
    t = threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT))
    t.start()
    return t


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to self")
def test_ctrl_c_stops_a_long_step():
    sc = ps.narrow_passage().with_duration(1e6)
    sim = ps.Simulation(sc)
    timer = interrupt_soon()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        sim.step(10**9)
    timer.join()
    assert time.monotonic() - start < 5.0
    k = sim.step_index
    assert 0 < k < sc.steps
    assert sim.step() is True and sim.step_index == k + 1


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to self")
def test_ctrl_c_stops_a_run():
    sc = ps.narrow_passage().with_duration(1e6)
    timer = interrupt_soon()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        ps.run(sc, trajectories=False)
    timer.join()
    assert time.monotonic() - start < 5.0


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to self")
def test_ctrl_c_stops_a_run_into_a_directory_without_leaving_its_files(tmp_path):
    sc = ps.narrow_passage().with_duration(1e6)
    out = tmp_path / "run"
    timer = interrupt_soon()
    with pytest.raises(KeyboardInterrupt):
        ps.run(sc, out=out, trajectories=False)
    timer.join()
    # Only the marker of the directory taken: no partial file, no summary.json.
    assert [p.name for p in out.iterdir()] == [".phaseswarm-output.json"]
    # A later run takes it (another scenario's: with force=True).
    ps.run(sc.with_duration(1.0), out=out, trajectories=False, force=True)
    assert (out / "summary.json").exists()
