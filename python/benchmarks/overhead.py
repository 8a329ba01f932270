"""The binding's per-step overhead at N robots (default 1,000), measured in one process.

    python python/benchmarks/overhead.py [--robots 1000] [--steps 400] [--repeats 5]

Three ways to take the same number of steps of the same scenario (a square lattice, cbf):
  rust      the core loop in Rust alone (`_phaseswarm.bench_rust_steps`: no GIL release, no
            signal checks) — the reference;
  step(n)   `sim.step(n=steps)` from Python (GIL released, a signal check every ~20k
            robot-steps);
  nominal   a Python loop of `sim.step(nominal=U)`, one step per call (U: N x 2 float64),
            against the Rust loop of `step_with_nominal` with the same U.
Times are the calling thread's CPU time (time.thread_time: every variant runs on that thread,
the GIL release included), so other processes on a shared machine do not count; each is
repeated, interleaved, and the fastest repeat is kept. Overhead per step =
(binding time - Rust time) / steps. Also prints the cost of reading `sim.positions` (a copy).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import phaseswarm as ps
from phaseswarm import _phaseswarm


def lattice(n: int, method: str) -> ps.Scenario:
    cols = int(np.ceil(np.sqrt(n)))
    side = cols * 1.0 + 10.0
    return ps.load_scenario(f"""
version = 1
name = "lattice-{n}"
method = "{method}"
duration = 1000.0
[field]
min = [0.0, 0.0]
max = [{side}, {side}]
[robots]
lattice = {{ kind = "square", origin = [5.0, 5.0], count = {n}, columns = {cols}, spacing = 1.0 }}
[leader]
waypoints = [[5.0, 5.0], [{side - 5.0}, {side - 5.0}]]
cruise_speed = 0.1
[target]
point = [{side - 5.0}, {side - 5.0}]
""")


def best(f, repeats: int) -> float:
    return min(f() for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=1000)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--method", default="cbf")
    ap.add_argument(
        "--only",
        choices=["rust", "step(n)", "rust nominal", "nominal"],
        help="run one variant once and print nothing (for instruction counts under callgrind)",
    )
    args = ap.parse_args()
    sc, k = lattice(args.robots, args.method), args.steps
    u = np.tile([0.05, 0.02], (sc.n_robots, 1))

    def rust():
        t = time.thread_time()
        _phaseswarm.bench_rust_steps(sc, k)
        return time.thread_time() - t

    def rust_nominal():
        t = time.thread_time()
        _phaseswarm.bench_rust_steps(sc, k, u)
        return time.thread_time() - t

    def step_n():
        sim = ps.Simulation(sc)
        t = time.thread_time()
        sim.step(k)
        return time.thread_time() - t

    def step_nominal():
        sim = ps.Simulation(sc)
        step = sim.step
        t = time.thread_time()
        for _ in range(k):
            step(nominal=u)
        return time.thread_time() - t

    variants = {"rust": rust, "step(n)": step_n, "rust nominal": rust_nominal, "nominal": step_nominal}
    if args.only:
        variants[args.only]()
        return
    # Interleave the four so that a change of machine load hits them alike.
    times = {"rust": [], "step(n)": [], "rust nominal": [], "nominal": []}
    for _ in range(args.repeats):
        times["rust"].append(rust())
        times["step(n)"].append(step_n())
        times["rust nominal"].append(rust_nominal())
        times["nominal"].append(step_nominal())
    t = {name: min(v) for name, v in times.items()}
    us = {name: v / k * 1e6 for name, v in t.items()}
    sim = ps.Simulation(sc)
    sim.step()
    reads = 2000
    t0 = time.thread_time()
    for _ in range(reads):
        sim.positions
    read_us = (time.thread_time() - t0) / reads * 1e6

    # The conversion alone: a finished simulation reads and checks U, then does not step.
    done = ps.Simulation(sc.with_duration(sc.params["tc"]))
    done.run_to_end()
    t0 = time.thread_time()
    for _ in range(reads):
        done.step(nominal=u)
    convert_us = (time.thread_time() - t0) / reads * 1e6

    print(f"N = {sc.n_robots}, method {sc.method}, {k} steps, best of {args.repeats}")
    print(f"  rust loop (step)                 {us['rust']:9.2f} us/step")
    print(f"  sim.step(n={k})                 {us['step(n)']:9.2f} us/step  ratio {t['step(n)'] / t['rust']:.4f}"
          f"  overhead {us['step(n)'] - us['rust']:+.2f} us/step")
    print(f"  rust loop (step_with_nominal)    {us['rust nominal']:9.2f} us/step")
    print(f"  sim.step(nominal=U), 1 per call  {us['nominal']:9.2f} us/step  ratio {t['nominal'] / t['rust nominal']:.4f}"
          f"  overhead {us['nominal'] - us['rust nominal']:+.2f} us/step")
    print(f"  reading sim.positions (N x 2 copy) {read_us:.2f} us")
    print(f"  sim.step(nominal=U) conversion alone (call, U checked and copied, no step) {convert_us:.2f} us")


if __name__ == "__main__":
    main()
