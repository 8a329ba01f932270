"""Bring your own nominal controller: go-to-goal for every robot, through the CBF filter.

    python python/examples/custom_nominal.py [--out out/custom_nominal.png] [--steps 3000]

Every robot is driven straight at the target, u_hat = k (goal - x) - k_d v, which would pile
the swarm into one point; `sim.step(nominal=u_hat)` runs each robot's CBF-QP on it, so the
safety distance r_s holds. The same input without the filter (method `forces`, no QP) is run
beside it. Plots the minimum pair distance of both; matplotlib is optional.
"""

from __future__ import annotations

import argparse

import numpy as np

import phaseswarm as ps
from _plotting import pyplot, save


def min_pair_distance(x: np.ndarray) -> float:
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    return float(d.min())


def go_to_goal(sim: ps.Simulation, goal: np.ndarray, k: float = 2.0, k_d: float = 1.0) -> np.ndarray:
    return k * (goal - sim.positions) - k_d * sim.velocities


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/custom_nominal.png")
    ap.add_argument("--steps", type=int, default=3000)
    args = ap.parse_args()

    base = ps.narrow_passage().with_jitter(0.1).with_seed(1)
    goal = np.array([4.0, 8.0])  # a point on the start side: everyone wants the same spot
    r_s = base.params["r_s"]
    curves = {}
    for method in ("cbf", "forces"):
        sim = ps.Simulation(base.with_method(method))
        t, dmin = [], []
        for _ in range(args.steps):
            if not sim.step(nominal=go_to_goal(sim, goal)):
                break
            t.append(sim.time)
            dmin.append(min_pair_distance(sim.positions))
        curves[method] = (np.array(t), np.array(dmin))
        print(f"{method:6s}: min pair distance {min(dmin):.4f} m (r_s = {r_s} m)")
    assert curves["cbf"][1].min() >= r_s - 1e-6, "the CBF filter keeps r_s"

    plt = pyplot()
    if plt is None:
        return
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for method, (t, d) in curves.items():
        label = "go-to-goal through the CBF-QP" if method == "cbf" else "go-to-goal, no filter"
        ax.plot(t, d, label=label)
    ax.axhline(r_s, color="k", ls="--", lw=1, label="r_s")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("min pair distance (m)")
    ax.legend()
    save(fig, args.out)


if __name__ == "__main__":
    main()
