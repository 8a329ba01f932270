#!/usr/bin/env python3
"""Pairwise comparison of the fast-math study (studies/fast-math/methods.toml).

    python3 studies/fast-math/compare.py DIR/runs.csv

For every method: success rate with numerics exact and fast (Wilson 95 % intervals), how many of
the paired runs (same method, same seed) change outcome (success, failure mode), the largest
change of the minimum pair distance, of the final centre-to-target distance and of the success
time, how many pairs differ in any of these at all (bits), and the smallest minimum pair
distance of each. Prints a Markdown table. Standard library only.
"""
import csv
import math
import sys
from collections import defaultdict

Z = 1.959963984540054  # 97.5 % quantile of the standard normal


def wilson(k, n):
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    d = 1 + Z * Z / n
    c = (p + Z * Z / (2 * n)) / d
    h = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def main(path):
    runs = defaultdict(dict)  # method -> seed -> numerics -> row
    order = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["status"] != "ok":
                sys.exit(f"run {row['run']} did not complete: {row['status']} {row['error']}")
            m = row["method"]
            if m not in order:
                order.append(m)
            runs[m].setdefault(row["seed"], {})[row["numerics"]] = row
    print("| method | runs | success exact | success fast | outcome changed | failure mode changed "
          "| pairs with different bits | max change: min pair distance (m) | final centre distance (m) "
          "| success time (s) | min pair distance exact / fast (m) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    totals = [0, 0, 0]
    for m in order:
        pairs = [(v["exact"], v["fast"]) for v in runs[m].values() if "exact" in v and "fast" in v]
        n = len(pairs)
        ke = sum(e["success"] == "1" for e, _ in pairs)
        kf = sum(f["success"] == "1" for _, f in pairs)
        changed = sum(e["success"] != f["success"] for e, f in pairs)
        mode = sum(e["failure_mode"] != f["failure_mode"] for e, f in pairs)
        dmin = max(abs(float(e["min_pair_distance"]) - float(f["min_pair_distance"])) for e, f in pairs)
        keys = ("min_pair_distance", "final_center_distance", "success_time", "min_obstacle_clearance")
        differ = sum(any(e[k] != f[k] for k in keys) for e, f in pairs)
        dfin = max(abs(float(e["final_center_distance"]) - float(f["final_center_distance"])) for e, f in pairs)
        both = [(e, f) for e, f in pairs if e["success_time"] and f["success_time"]]
        dsucc = max((abs(float(e["success_time"]) - float(f["success_time"])) for e, f in both), default=0.0)
        me = min(float(e["min_pair_distance"]) for e, _ in pairs)
        mf = min(float(f["min_pair_distance"]) for _, f in pairs)
        le, he = wilson(ke, n)
        lf, hf = wilson(kf, n)
        totals[0] += n
        totals[1] += changed
        totals[2] += mode
        print(f"| {m} | {n} | {ke / n:.3f} [{le:.3f}, {he:.3f}] | {kf / n:.3f} [{lf:.3f}, {hf:.3f}] "
              f"| {changed} | {mode} | {differ} | {dmin:.3g} | {dfin:.3g} | {dsucc:.3g} | {me:.4f} / {mf:.4f} |")
    print(f"\n{totals[0]} pairs: {totals[1]} change success, {totals[2]} change failure mode.")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
