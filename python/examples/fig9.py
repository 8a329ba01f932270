"""The paper's Fig. 9 from Python: centre-to-target distance over time, cbf and cbf-cos.

    python python/examples/fig9.py [--out out/fig9.png] [--duration 200]

One `phaseswarm.run` per method on the built-in narrow passage (the paper's Fig. 5 scene);
matplotlib draws one panel per run with the target radius and the success or stall time.
matplotlib is optional: without it the numbers are printed and the script exits 0.
"""

from __future__ import annotations

import argparse

import phaseswarm as ps
from _plotting import pyplot, save


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/fig9.png", help="figure file (PNG, SVG, PDF)")
    ap.add_argument("--duration", type=float, default=200.0, help="simulated time (s)")
    args = ap.parse_args()

    base = ps.narrow_passage().with_duration(args.duration)
    runs = {m: ps.run(base.with_method(m), trajectories=False) for m in ("cbf", "cbf-cos")}
    for m, r in runs.items():
        s = r.summary
        print(
            f"{m:8s} success_time={s['success_time']} stall_time={s['stall_time']} "
            f"failure_mode={s['failure_mode']} final centre distance {s['final_center_distance']:.3f} m"
        )
    plt = pyplot()
    if plt is None:
        return

    fig, axes = plt.subplots(1, len(runs), figsize=(10, 3.6), sharey=True)
    for ax, (m, r) in zip(axes, runs.items()):
        series, s = r.series, r.summary
        ax.plot(series["t"], series["center_distance"], color="tab:blue", lw=1.5)
        ax.axhline(base.target_radius, color="gray", ls="--", lw=1, label="target radius")
        for key, color in (("success_time", "tab:green"), ("stall_time", "tab:red")):
            if s[key] is not None:
                ax.axvline(s[key], color=color, lw=1, label=key.replace("_", " "))
        ax.set_title(f"{m}: {s['failure_mode']}")
        ax.set_xlabel("t (s)")
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_ylabel("centre to target (m)")
    fig.suptitle("Fig. 9: distance of the swarm centre from the target")
    save(fig, args.out)


if __name__ == "__main__":
    main()
