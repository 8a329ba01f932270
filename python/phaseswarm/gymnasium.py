"""Gymnasium environments of phaseswarm scenarios: one centralized agent that gives every
robot's nominal input at once (action N × 2), with every robot's CBF-QP as the safety layer.

``import phaseswarm.gymnasium`` registers

- ``phaseswarm/NarrowPassage-v0``: the paper's narrow passage (20 robots, 200 s);
- ``phaseswarm/CourseSlalom-v0``, ``phaseswarm/CourseForest-v0``: the shipped obstacle courses
  (56 and 72 robots);

each with the CBF rows of ``cbf-robust``. ``gymnasium.make(id, **options)`` takes the options
of :class:`PhaseswarmEnv` (``method``, ``neighbors``, ``obstacles``, ``max_input``, ``jitter``,
``hold``, ``duration``, ``faults``, ``params``, ``reward``, ``render_mode``).

- Action: ``Box(-max_input, max_input, (N, 2), float32)``, row i robot i's nominal input û_i (N).
- Observation: ``Box(-inf, inf, (N, D), float32)``, row i robot i's local observation (the
  layout of :mod:`phaseswarm.pettingzoo`); ``env.unwrapped.state()`` is the global state.
- Reward: the mean over robots of :mod:`phaseswarm.pettingzoo`'s per-robot reward.
- ``terminated`` on arrive-and-stay, ``truncated`` at the scenario's duration; ``info``:
  ``qp_relaxed`` (robots whose QP was relaxed this step), ``intervention`` (mean ‖u* − û‖, N),
  ``center_distance`` (m), ``arrived``.

:class:`PhaseswarmVectorEnv` (``gymnasium.make_vec(id, num_envs=E)`` or directly) steps E
environments in one call into Rust with the GIL released, on ``threads`` threads across
environments, with Gymnasium's vector API (autoreset on the next step).
"""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
    from gymnasium.vector import VectorEnv
except ImportError as e:  # pragma: no cover - exercised without the extras
    raise ImportError("phaseswarm.gymnasium needs gymnasium: pip install 'phaseswarm[env]'") from e

from . import _envcore
from . import _phaseswarm as _native
from ._envcore import DEFAULT_MAX_INPUT, SwarmEpisode

try:  # gymnasium >= 1.0
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP = AutoresetMode.NEXT_STEP
except ImportError:  # pragma: no cover
    _NEXT_STEP = "NextStep"

__all__ = ["PhaseswarmEnv", "PhaseswarmVectorEnv", "ENV_IDS"]

#: Registered ids and the scene each runs.
ENV_IDS = {
    "phaseswarm/NarrowPassage-v0": "narrow-passage",
    "phaseswarm/CourseSlalom-v0": "course-slalom",
    "phaseswarm/CourseForest-v0": "course-forest",
}


def _episode(scenario, method, options) -> SwarmEpisode:
    sc = _envcore.resolve_scenario(
        scenario,
        method,
        options.pop("duration", None),
        options.pop("faults", None),
        options.pop("params", None),
    )
    return SwarmEpisode(sc, **options)


class PhaseswarmEnv(gymnasium.Env):
    """See the module documentation."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario=None,
        method: Optional[str] = "cbf-robust",
        *,
        render_mode: Optional[str] = None,
        max_input: float = DEFAULT_MAX_INPUT,
        **options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of {self.metadata['render_modes']}")
        self._ep = _episode(scenario, method, dict(options, max_input=max_input))
        n, d = self._ep.n, self._ep.obs_dim
        self.render_mode = render_mode
        self.action_space = spaces.Box(-max_input, max_input, (n, 2), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (n, d), np.float32)
        self._frames = []

    @property
    def simulation(self):
        """The underlying :class:`phaseswarm.Simulation`."""
        return self._ep.sim

    def state(self) -> np.ndarray:
        """The global state: positions, velocities, cos φ, sin φ of every robot (6N)."""
        return self._ep.state()

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(0, 2**31 - 1)) if seed is None else int(seed)
        self._ep.reset(episode_seed)
        self._frames = []
        if self.render_mode == "rgb_array":
            self._keep_frame()
        return self._ep.observations(), {"seed": episode_seed, "center_distance": self._ep.center_distance()}

    def step(self, action):
        if self._ep.sim is None:
            raise RuntimeError("step() before reset()")
        rewards, terminated, truncated, intervention = self._ep.step(action)
        s = self._ep.sim
        info = {
            "qp_relaxed": int(np.count_nonzero(s.qp_status == "relaxed")),
            "intervention": float(intervention.mean()),
            "center_distance": self._ep.center_distance(),
            "arrived": bool(self._ep.arrived),
        }
        if self.render_mode == "rgb_array":
            self._keep_frame()
        return self._ep.observations(), float(rewards.mean()), bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode is None:
            return None
        if not self._frames:
            raise RuntimeError("render() before reset()")
        return _envcore.render_rgb(self._ep.scenario, self._frames)

    def _keep_frame(self) -> None:
        s = self._ep.sim
        self._frames.append((s.time, s.positions, s.velocities, s.phases, s.inputs))
        del self._frames[:-60]


class PhaseswarmVectorEnv(VectorEnv):
    """``num_envs`` copies of a scenario stepped together in Rust (GIL released, ``threads``
    threads across environments). Observations E × N × D, actions E × N × 2, rewards (E,);
    an environment that ended is reset by the next ``step`` (its action then ignored, reward
    0), as Gymnasium's ``AutoresetMode.NEXT_STEP``. ``infos`` holds ``intervention`` and
    ``center_distance`` arrays."""

    metadata = {"autoreset_mode": _NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario=None,
        method: Optional[str] = "cbf-robust",
        *,
        threads: int = 1,
        max_input: float = DEFAULT_MAX_INPUT,
        **options: Any,
    ) -> None:
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs}")
        if int(threads) != threads or threads < 1:
            raise ValueError(f"threads: must be an integer >= 1, got {threads}")
        options.pop("render_mode", None)
        self.num_envs = int(num_envs)
        self.threads = int(threads)
        self._eps = [_episode(scenario, method, dict(options, max_input=max_input)) for _ in range(self.num_envs)]
        ep = self._eps[0]
        n, d = ep.n, ep.obs_dim
        self.single_action_space = spaces.Box(-max_input, max_input, (n, 2), np.float32)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (n, d), np.float32)
        self.action_space = spaces.Box(-max_input, max_input, (self.num_envs, n, 2), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.num_envs, n, d), np.float32)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._distance = np.zeros(self.num_envs)
        # Per environment: steps taken, since when the centre is inside the target (NaN: it is
        # not), whether the swarm has arrived and stayed.
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._inside_since = np.full(self.num_envs, np.nan)
        self._arrived = np.zeros(self.num_envs, dtype=bool)
        self._seed_rng = np.random.default_rng()

    def _sims(self):
        return [ep.sim for ep in self._eps]

    def _observe(self) -> np.ndarray:
        ep = self._eps[0]
        return _native.observe_batch(self._sims(), ep.neighbors, ep.obstacles, self.threads)

    def _reset_one(self, e: int, seed: int) -> None:
        ep = self._eps[e]
        ep.reset(seed)
        self._distance[e] = ep.center_distance()
        self._steps[e] = 0
        self._inside_since[e] = np.nan
        self._arrived[e] = False

    def reset(self, *, seed=None, options: Optional[dict] = None):
        if seed is None:
            self._seed_rng = np.random.default_rng()
            seeds = [int(x) for x in self._seed_rng.integers(0, 2**31 - 1, self.num_envs)]
        elif isinstance(seed, int):
            self._seed_rng = np.random.default_rng(seed)
            seeds = [seed + e for e in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: {len(seeds)} seeds for {self.num_envs} environments")
        for e, s in enumerate(seeds):
            self._reset_one(e, s)
        self._needs_reset[:] = False
        return self._observe(), {"seed": np.array(seeds)}

    def step(self, actions):
        if self._eps[0].sim is None:
            raise RuntimeError("step() before reset()")
        ep0 = self._eps[0]
        u = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, ep0.n, 2)
        if not np.all(np.isfinite(u)):
            raise ValueError("actions: every nominal input must be finite")
        u = np.clip(u, -ep0.max_input, ep0.max_input)
        resetting = self._needs_reset
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        intervention = np.zeros((self.num_envs, ep0.n))
        if resetting.any():
            for e in np.flatnonzero(resetting):
                self._reset_one(int(e), int(self._seed_rng.integers(0, 2**31 - 1)))
            idx = np.flatnonzero(~resetting)
            sims = [self._eps[e].sim for e in idx]
            u = u[idx]
        else:
            idx = slice(None)
            sims = self._sims()
        if len(sims):
            running, center, interv = _native.step_batch(sims, u, self.threads)
            before = self._distance[idx].copy()
            after = np.hypot(center[:, 0] - ep0.target[0], center[:, 1] - ep0.target[1])
            self._distance[idx] = after
            intervention[idx] = interv
            self._steps[idx] += 1
            t = self._steps[idx] * ep0.tc
            inside = after <= ep0.target_radius
            since = np.where(inside, np.fmin(self._inside_since[idx], t), np.nan)
            self._inside_since[idx] = since
            was = self._arrived[idx]
            now = inside & ~was & (t - since >= ep0.hold - 1e-9)
            arrived = was | now
            self._arrived[idx] = arrived
            w = ep0.weights
            if w is not None:
                rewards[idx] = (
                    w.progress * (before - after) + w.arrive * now - w.intervention * interv.mean(axis=1)
                )
            else:
                for j, e in enumerate(np.arange(self.num_envs)[idx]):
                    ep = self._eps[e]
                    facts = _envcore.StepFacts(before[j], after[j], interv[j], bool(now[j]), ep.sim)
                    rewards[e] = float(np.mean(ep.reward_fn(facts)))
            terminated[idx] = arrived
            truncated[idx] = ~running & ~arrived
        self._needs_reset = terminated | truncated
        infos = {"intervention": intervention.mean(axis=1), "center_distance": self._distance.copy()}
        return self._observe(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs) -> None:
        self._eps = []


def _register() -> None:
    for env_id, scene in ENV_IDS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="phaseswarm.gymnasium:PhaseswarmEnv",
            kwargs={"scenario": scene},
            vector_entry_point="phaseswarm.gymnasium:PhaseswarmVectorEnv",
        )


_register()
