"""Learn a nominal controller with a policy gradient in numpy, the CBF-QP as the safety layer.

    python python/examples/policy_gradient.py [--minutes 3] [--envs 16] [--horizon 20]

The learned nominal input replaces the paper's guidance (Eq. 14's virtual forces and the
oscillator's phase term): every robot applies the same linear Gaussian policy to its own
local observation (phaseswarm.pettingzoo's layout: velocity, phase, leader flag, the
leader's heading when received, the nearest neighbours and obstacle points),
û_i = θ · [o_i, 1] + σ ε, and every robot's CBF-QP (cbf-robust's rows) filters it. Training
is REINFORCE with a mean baseline over the Gymnasium vector environment (one Rust call per
step for all environments), on episodes of ``--horizon`` seconds of the jittered narrow
passage, reward: the swarm centre's progress towards the target minus 0.01 × the safety
layer's intervention.

It then runs the learned policy (its mean, σ = 0) and the methods cbf-cos (the paper's) and
cbf-robust on the same held-out seeds for the full scenario and prints the centre's final
distance to the target, whether the target was reached and the closest pair. No
deep-learning framework: numpy only.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import phaseswarm as ps
from phaseswarm.gymnasium import PhaseswarmVectorEnv


def features(obs: np.ndarray) -> np.ndarray:
    """[o, 1] per robot: (..., D) -> (..., D + 1)."""
    ones = np.ones(obs.shape[:-1] + (1,), dtype=np.float64)
    return np.concatenate([obs.astype(np.float64), ones], axis=-1)


def train(minutes: float, envs: int, horizon: float, sigma: float, lr: float, seed: int):
    env = PhaseswarmVectorEnv(envs, duration=horizon, threads=2)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    d = obs.shape[-1] + 1
    theta = np.zeros((d, 2))
    # A hint of structure to start from: follow the leader's heading when received, damp velocity.
    theta[5, 0] = theta[6, 1] = 1.0
    theta[0, 0] = theta[1, 1] = -1.0
    steps = int(round(horizon / 0.02)) + 1
    t_end = time.time() + 60 * minutes
    it = 0
    history = []
    while time.time() < t_end:
        obs, _ = env.reset(seed=int(rng.integers(0, 1000)))
        grads = np.zeros((steps, envs, d, 2))
        rewards = np.zeros((steps, envs))
        for k in range(steps):
            phi = features(obs)                      # E, N, d
            mean = phi @ theta                       # E, N, 2
            noise = rng.standard_normal(mean.shape)
            action = mean + sigma * noise
            # d log π / d θ = φ ⊗ (a − μ) / σ², summed over robots (they share θ).
            grads[k] = np.einsum("end,enc->edc", phi, noise / sigma)
            obs, r, term, trunc, _ = env.step(action.astype(np.float32))
            rewards[k] = r
            if (term | trunc).all():
                steps_done = k + 1
                break
        else:
            steps_done = steps
        ret = np.cumsum(rewards[:steps_done][::-1], axis=0)[::-1]   # reward to go
        adv = ret - ret.mean(axis=1, keepdims=True)
        g = np.einsum("te,tedc->dc", adv, grads[:steps_done]) / (envs * steps_done)
        theta += lr * g / (np.linalg.norm(g) + 1e-8)
        it += 1
        history.append(float(rewards[:steps_done].sum(axis=0).mean()))
        print(f"iteration {it}: mean return {history[-1]:.3f}", flush=True)
    return theta, history


def evaluate(theta, seeds, sc):
    """The learned mean policy and two methods on the full scenario for each seed."""
    out = {}
    for name in ("learned", "cbf-cos", "cbf-robust"):
        finals, reached, closest = [], 0, np.inf
        for s in seeds:
            run_sc = sc.with_seed(s).with_jitter(0.1)
            if name == "learned":
                sim = ps.Simulation(run_sc.with_method("cbf-robust"))
                while True:
                    u = features(sim.local_observations()) @ theta
                    if not sim.step(nominal=np.clip(u, -10, 10)):
                        break
            else:
                sim = ps.Simulation(run_sc.with_method(name))
                sim.run_to_end()
            m = sim.metrics
            finals.append(m["final_center_distance"])
            reached += m["success_time"] is not None
            closest = min(closest, m["min_pair_distance"])
        out[name] = (float(np.median(finals)), reached, closest)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--horizon", type=float, default=20.0, help="training episode length (s)")
    ap.add_argument("--sigma", type=float, default=0.5)
    ap.add_argument("--lr", type=float, default=0.05)
    ap.add_argument("--eval-seeds", type=int, default=5)
    ap.add_argument("--eval-duration", type=float, default=None, help="evaluation run length (s; default: the scenario's)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.time()
    theta, hist = train(args.minutes, args.envs, args.horizon, args.sigma, args.lr, args.seed)
    print(f"trained {len(hist)} iterations in {time.time() - t0:.0f} s")
    sc = ps.narrow_passage()
    if args.eval_duration:
        sc = sc.with_duration(args.eval_duration)
    res = evaluate(theta, range(1000, 1000 + args.eval_seeds), sc)
    print(f"\nnarrow passage, {sc.duration:.0f} s, held-out seeds 1000..{999 + args.eval_seeds}:")
    print("| nominal | median final centre distance (m) | reached the target | closest pair (m) |")
    print("|---|---|---|---|")
    for name, (med, reached, closest) in res.items():
        print(f"| {name} | {med:.2f} | {reached}/{args.eval_seeds} | {closest:.4f} |")


if __name__ == "__main__":
    main()
