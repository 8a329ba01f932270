"""A PettingZoo ``ParallelEnv`` of a phaseswarm scenario, with every robot's CBF-QP as the
safety layer.

>>> from phaseswarm.pettingzoo import parallel_env
>>> env = parallel_env()                       # the narrow passage, cbf-robust's safety rows
>>> obs, infos = env.reset(seed=0)
>>> actions = {a: env.action_space(a).sample() for a in env.agents}
>>> obs, rewards, terminations, truncations, infos = env.step(actions)

- Agents: the robots, ``robot_0`` … ``robot_{N-1}``.
- Action: the robot's nominal input û (N), ``Box(-max_input, max_input, (2,), float32)``
  (``max_input`` = 10 N by default; values outside are clipped). Every robot's CBF-QP (Eq. 15
  over the method's half-planes) filters it before it acts, so any policy, a random one too,
  keeps r_s between robots and r_so to obstacles as the methods do (up to the methods' own
  sampled-data tolerance).
- Observation: the robot's own local view only, float32 of length 8 + 5k + 3m
  (k = ``neighbors``, 6 by default; m = ``obstacles``, 2): own velocity (2), cos/sin of its
  phase (2), a leader flag (1), the leader's heading and a received flag (3; received when the
  leader is within r_v), then the k nearest robots within r_v (relative position, relative
  velocity, mask: 5 each, zero-padded), then the m nearest obstacle points within r_v
  (relative position, mask: 3 each). ``state()`` is the global state: positions, velocities,
  cos φ, sin φ of every robot (6N).
- Reward (configurable with ``reward=``: weights or a callable of
  :class:`phaseswarm._envcore.StepFacts`): ``progress`` × the swarm centre's approach to the
  target in the step (m, shared) + ``arrive`` once on arrive-and-stay (shared) −
  ``intervention`` × ‖u*_i − û_i‖ (the robot's own safety-layer intervention, N); weights 1,
  10, 0.01.
- Episode: terminated when the swarm arrives and stays (its centre within the target radius
  for ``hold`` = 30 s), truncated at the scenario's duration. Fault models and failures act as
  in scenario files (a failed robot's action is ignored).
- ``reset(seed=s)`` lays the robots out with the scenario's seeded jitter (``jitter`` = 0.1 m,
  0 for the exact layout) and seeds the methods' own randomness.
- ``render_mode="rgb_array"``: frames drawn by phaseswarm's animation renderer.
- ``env.simulation`` is the underlying :class:`phaseswarm.Simulation`.
"""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

try:
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ImportError as e:  # pragma: no cover - exercised without the extras
    raise ImportError(
        "phaseswarm.pettingzoo needs pettingzoo and gymnasium: pip install 'phaseswarm[env]'"
    ) from e

from . import _envcore
from ._envcore import DEFAULT_MAX_INPUT, RewardWeights, StepFacts, SwarmEpisode

__all__ = ["parallel_env", "PhaseswarmParallelEnv", "RewardWeights", "StepFacts"]


class PhaseswarmParallelEnv(ParallelEnv):
    """See the module documentation."""

    metadata = {
        "name": "phaseswarm_v0",
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario=None,
        method: Optional[str] = "cbf-robust",
        *,
        neighbors: int = 6,
        obstacles: int = 2,
        max_input: float = DEFAULT_MAX_INPUT,
        jitter: float = 0.1,
        hold: float = 30.0,
        duration: Optional[float] = None,
        faults: Optional[Dict[str, Any]] = None,
        params: Optional[Dict[str, float]] = None,
        reward=None,
        render_mode: Optional[str] = None,
        threads: int = 1,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of {self.metadata['render_modes']}")
        sc = _envcore.resolve_scenario(scenario, method, duration, faults, params)
        self._ep = SwarmEpisode(
            sc,
            neighbors=neighbors,
            obstacles=obstacles,
            max_input=max_input,
            jitter=jitter,
            hold=hold,
            reward=reward,
            threads=threads,
        )
        self.render_mode = render_mode
        n = self._ep.n
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.observation_spaces = {
            a: spaces.Box(-np.inf, np.inf, (self._ep.obs_dim,), np.float32)
            for a in self.possible_agents
        }
        self.action_spaces = {
            a: spaces.Box(-max_input, max_input, (2,), np.float32) for a in self.possible_agents
        }
        self.state_space = spaces.Box(-np.inf, np.inf, (self._ep.state_dim,), np.float32)
        self._rng = np.random.default_rng()
        self._frames = []

    # --- the PettingZoo API -------------------------------------------------------------------

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    @property
    def simulation(self):
        """The underlying :class:`phaseswarm.Simulation` (None before the first reset)."""
        return self._ep.sim

    @property
    def scenario(self):
        """The scenario of the current episode (its seed and jitter applied)."""
        return getattr(self._ep, "scenario", self._ep.base)

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            episode_seed = int(seed)
        else:
            episode_seed = int(self._rng.integers(0, 2**31 - 1))
        self._ep.reset(episode_seed)
        self.agents = list(self.possible_agents)
        self._frames = []
        obs = self._obs()
        infos = {a: {"seed": episode_seed} for a in self.agents}
        return obs, infos

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        u = np.zeros((self._ep.n, 2))
        for a, act in actions.items():
            if a not in self._index:
                raise KeyError(f"actions: unknown agent {a!r}")
            u[self._index[a]] = np.asarray(act, dtype=np.float64).reshape(2)
        rewards, terminated, truncated, intervention = self._ep.step(u)
        obs = self._obs()
        status = self._ep.sim.qp_status
        rew = {a: float(rewards[i]) for i, a in enumerate(self.agents)}
        terms = {a: bool(terminated) for a in self.agents}
        truncs = {a: bool(truncated) for a in self.agents}
        infos = {
            a: {"qp": str(status[i]), "intervention": float(intervention[i])}
            for i, a in enumerate(self.agents)
        }
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "rgb_array":
            self._keep_frame()
        return obs, rew, terms, truncs, infos

    def state(self) -> np.ndarray:
        return self._ep.state()

    def render(self):
        if self.render_mode is None:
            return None
        if self._ep.sim is None:
            raise RuntimeError("render() before reset()")
        if not self._frames:
            self._keep_frame()
        return _envcore.render_rgb(self.scenario, self._frames)

    def close(self) -> None:
        self._frames = []

    # --- helpers -------------------------------------------------------------------------------

    def _obs(self) -> Dict[str, np.ndarray]:
        o = self._ep.observations()
        return {a: o[self._index[a]] for a in self.agents}

    def _keep_frame(self) -> None:
        s = self._ep.sim
        self._frames.append((s.time, s.positions, s.velocities, s.phases, s.inputs))
        del self._frames[:-60]


def parallel_env(scenario=None, method: Optional[str] = "cbf-robust", **options) -> PhaseswarmParallelEnv:
    """A :class:`PhaseswarmParallelEnv` of ``scenario`` (None: the built-in narrow passage; a
    shipped scene's name such as ``"course-slalom"``; a scenario file; TOML text; or a
    :class:`phaseswarm.Scenario`) under ``method`` (the CBF rows of that method filter the
    actions; None keeps the scenario's). ``options``: ``neighbors``, ``obstacles``,
    ``max_input``, ``jitter``, ``hold``, ``duration``, ``faults``, ``params``, ``reward``,
    ``render_mode``, ``threads``."""
    return PhaseswarmParallelEnv(scenario, method, **options)

