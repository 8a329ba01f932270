"""Agent-steps per second: phaseswarm's environments (CBF-QP safety layer on) against VMAS,
side by side in one process.

    python python/benchmarks/vmas_compare.py [--envs 1 64 1024] [--threads 1 2] [--seconds 3]

phaseswarm: the narrow passage, 20 robots, method cbf-robust (every robot senses its
neighbours and obstacles within r_v and solves its CBF-QP each step), random nominal inputs;
through the Python API users call: the PettingZoo ParallelEnv's dicts at one environment, the
Gymnasium vector environment (one call into Rust per step, GIL released, threads across
environments) at every batch size. VMAS: ``vmas.make_env(SCENARIO, num_envs=E,
device="cpu", n_agents=20)`` with random actions, ``torch.set_num_threads(T)``; its step
integrates the agents' physics and collisions (no QP, no safety layer).

VMAS needs torch, which is several GB from PyPI with its CUDA libraries; this benchmark is
kept out of CI. To run the VMAS half, in a virtual environment:

    pip install torch vmas "./python[env]"
    # (or a CPU-only torch: pip install torch --index-url https://download.pytorch.org/whl/cpu)

Without vmas the script measures phaseswarm alone and prints, beside its figures, the VMAS
figures of the side-by-side run in the README (VMAS 1.5.2, torch 2.16.0 on the CPU, one torch
thread, the idle 2-core development machine).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

# VMAS 1.5.2 (torch 2.16.0, CPU), one torch thread, navigation with 20 agents: agent-steps per
# wall-clock second measured by this script beside phaseswarm (README, "Speed against VMAS").
VMAS_REFERENCE = {1: 587.0, 64: 1.45e4, 1024: 2.94e4}


#: "wall" (default) or "cpu": which clock the rates use. CPU time (of the whole process, every
#: thread) is the fairer figure on a shared machine; wall clock is what a user waits.
CLOCK = "wall"


def timed(step, min_seconds: float) -> tuple[float, int]:
    """Run ``step()`` until ``min_seconds`` of wall clock have passed (after one warm-up call);
    (seconds on :data:`CLOCK`, calls)."""
    step()
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        step()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= min_seconds:
            return (dt if CLOCK == "wall" else time.process_time() - c0), n


def phaseswarm_pettingzoo(seconds: float) -> float:
    from phaseswarm.pettingzoo import parallel_env

    env = parallel_env(method="cbf-robust")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = rng.uniform(-2, 2, (64, len(env.possible_agents), 2)).astype(np.float32)
    k = [0]

    def step():
        if not env.agents:
            env.reset()
        u = pool[k[0] % 64]
        k[0] += 1
        env.step({a: u[i] for i, a in enumerate(env.agents)})

    dt, n = timed(step, seconds)
    return n * len(env.possible_agents) / dt


def phaseswarm_vector(num_envs: int, threads: int, seconds: float) -> float:
    from phaseswarm.gymnasium import PhaseswarmVectorEnv

    env = PhaseswarmVectorEnv(num_envs, method="cbf-robust", threads=threads)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    n = env.single_action_space.shape[0]
    pool = rng.uniform(-2, 2, (8, num_envs, n, 2)).astype(np.float32)
    k = [0]

    def step():
        env.step(pool[k[0] % 8])
        k[0] += 1

    dt, calls = timed(step, seconds)
    return calls * num_envs * n / dt


def vmas_rate(scenario: str, num_envs: int, threads: int, seconds: float, n_agents: int):
    try:
        import torch
        import vmas
    except ImportError:
        return None
    torch.set_num_threads(threads)
    kwargs = {"n_agents": n_agents} if scenario == "navigation" else {}
    env = vmas.make_env(scenario, num_envs=num_envs, device="cpu", continuous_actions=True, **kwargs)
    env.reset()
    agents = env.agents

    def step():
        env.step([env.get_random_action(a) for a in agents])

    dt, calls = timed(step, seconds)
    return calls * num_envs * len(agents) / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", type=int, nargs="+", default=[1, 64, 1024])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seconds", type=float, default=3.0, help="measuring time per cell")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="rates per second of wall clock or of process CPU time (all threads)")
    args = ap.parse_args()
    global CLOCK
    CLOCK = args.clock
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    rows = []
    for threads in args.threads:
        for e in args.envs:
            ps_vec = phaseswarm_vector(e, threads, args.seconds)
            ps_pz = phaseswarm_pettingzoo(args.seconds) if e == 1 and threads == args.threads[0] else None
            vm = vmas_rate("navigation", e, threads, args.seconds, 20)
            ref = VMAS_REFERENCE.get(e) if threads == 1 else None
            rows.append((threads, e, ps_pz, ps_vec, vm, ref))
            print(f"threads {threads}, envs {e}: phaseswarm vector {ps_vec:.3g}/s"
                  + (f", PettingZoo {ps_pz:.3g}/s" if ps_pz else "")
                  + (f", VMAS navigation {vm:.3g}/s" if vm else ""), flush=True)
    print()
    print("| threads | environments | phaseswarm PettingZoo dicts | phaseswarm vector env | VMAS navigation (measured) | VMAS (README's run, 1 thread) | ratio |")
    print("|---|---|---|---|---|---|---|")
    for threads, e, pz, vec, vm, ref in rows:
        base = vm if vm else ref
        # The API users call: the PettingZoo dicts at one environment, the vector env at many.
        ours = pz if (e == 1 and pz) else vec
        ratio = f"{ours / base:.0f}×" if base else "—"
        f = lambda x: f"{x:.3g}" if x else "—"  # noqa: E731
        print(f"| {threads} | {e} | {f(pz)} | {f(vec)} | {f(vm)} | {f(ref)} | {ratio} |")
    print(f"\nagent-steps per {CLOCK}-clock second; phaseswarm: narrow passage, 20 robots, cbf-robust CBF-QP per robot per step.")


if __name__ == "__main__":
    main()
