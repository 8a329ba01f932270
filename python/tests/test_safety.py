"""The CBF safety filter keeps r_s against an adversarial nominal input."""

from __future__ import annotations

import numpy as np
import pytest

import phaseswarm as ps
from conftest import crowd_toml


def min_pair_distance(x: np.ndarray) -> float:
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    d[np.diag_indices(len(x))] = np.inf
    return float(d.min())


@pytest.mark.parametrize("method,seed", [("cbf", 1), ("cbf", 2), ("cbf-cos", 3), ("cbf-robust", 4)])
def test_a_crowd_driven_to_one_point_keeps_r_s(method, seed):
    sc = ps.load_scenario(crowd_toml(n=40, seed=seed, method=method, duration=60.0))
    r_s = sc.params["r_s"]
    rng = np.random.default_rng(seed)
    goal = np.array([8.0, 7.0]) + rng.uniform(-0.5, 0.5, 2)
    sim = ps.Simulation(sc)
    closest = np.inf
    filtered = 0
    for _ in range(1500):
        x = sim.positions
        u = 20.0 * (goal - x) + rng.normal(0.0, 2.0, x.shape)  # everyone to one point, shoving
        if not sim.step(nominal=u):
            break
        closest = min(closest, min_pair_distance(sim.positions))
        filtered += int(np.any(np.abs(sim.inputs - u) > 1e-9))
    assert closest >= r_s - 1e-6, f"{method}: closest pair {closest} < r_s = {r_s}"
    assert filtered > 0, "the filter acted"
    # The crowd did converge on the point (so the test is adversarial, not vacuous).
    spread = np.linalg.norm(sim.positions - goal, axis=1)
    assert np.median(spread) < 3.0
    assert sim.metrics["min_pair_distance"] >= r_s - 1e-6


def test_without_the_filter_the_same_input_breaks_r_s():
    sc = ps.load_scenario(crowd_toml(n=40, seed=1, method="forces", duration=30.0))
    sim = ps.Simulation(sc)
    goal = np.array([8.0, 7.0])
    closest = np.inf
    for _ in range(1000):
        sim.step(nominal=20.0 * (goal - sim.positions))
        closest = min(closest, min_pair_distance(sim.positions))
    assert closest < sc.params["r_s"] - 0.1
