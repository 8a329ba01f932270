"""A small sweep from Python: success rate against gap width, with Wilson 95 % intervals.

    python python/examples/sweep_gap.py [--seeds 8] [--jobs 2] [--out out/sweep_gap.png]

For each gap width, `--seeds` jittered runs (±0.1 m) of the narrow passage under cbf and
cbf-cos; a run succeeds when the swarm arrived and stayed (summary.json's
`arrived_and_stayed`). Runs go on a thread pool: `phaseswarm.run` releases the GIL, so the
threads really run in parallel. matplotlib is optional.
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ThreadPoolExecutor

import phaseswarm as ps
from _plotting import pyplot, save

GAPS = [1.7, 2.0, 2.3, 2.6, 2.9]
METHODS = ["cbf", "cbf-cos"]


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def one(method: str, gap: float, seed: int) -> bool:
    sc = ps.narrow_passage(gap=gap).with_method(method).with_jitter(0.1).with_seed(seed)
    return bool(ps.run(sc, trajectories=False).summary["arrived_and_stayed"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="out/sweep_gap.png")
    args = ap.parse_args()

    jobs = [(m, g, s) for m in METHODS for g in GAPS for s in range(args.seeds)]
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(lambda j: one(*j), jobs))
    table = {}
    for (m, g, _), ok in zip(jobs, results):
        k, n = table.get((m, g), (0, 0))
        table[(m, g)] = (k + ok, n + 1)
    print("method   gap   success  95 % Wilson")
    for (m, g), (k, n) in table.items():
        lo, hi = wilson(k, n)
        print(f"{m:8s} {g:4.1f}  {k:2d}/{n:<3d}   [{lo:.2f}, {hi:.2f}]")

    plt = pyplot()
    if plt is None:
        return
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for i, m in enumerate(METHODS):
        xs = [g + (i - 0.5) * 0.04 for g in GAPS]
        rates, lows, highs = [], [], []
        for g in GAPS:
            k, n = table[(m, g)]
            lo, hi = wilson(k, n)
            rates.append(k / n)
            lows.append(k / n - lo)
            highs.append(hi - k / n)
        ax.errorbar(xs, rates, yerr=[lows, highs], marker="o", capsize=3, label=m)
    ax.set_xlabel("gap width (m)")
    ax.set_ylabel("arrived and stayed")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"success vs gap, {args.seeds} seeds, Wilson 95 % intervals")
    ax.legend()
    save(fig, args.out)


if __name__ == "__main__":
    main()
