"""What the PettingZoo and Gymnasium environments share: the scenario they run, the safety
layer (every robot's CBF-QP, in Rust), observations, rewards and the end of an episode.

Kept free of pettingzoo and gymnasium imports (numpy only), so both wrappers and the vector
environment use one implementation.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Optional, Union

import numpy as np

from . import _phaseswarm as _native
from ._phaseswarm import Scenario, Simulation, load_scenario, narrow_passage

#: Scenes shipped with phaseswarm, by name (``scenarios/NAME.toml`` in the repository).
SHIPPED = ("narrow-passage", "course-slalom", "course-forest")

#: The default bound of every component of a nominal input (N): a robot's action is û ∈
#: [-DEFAULT_MAX_INPUT, DEFAULT_MAX_INPUT]². Eq. (14)'s own inputs on the narrow passage stay
#: below about 5 N except in the first steps.
DEFAULT_MAX_INPUT = 10.0


def resolve_scenario(
    scenario: Union[None, str, "os.PathLike[str]", Scenario],
    method: Optional[str],
    duration: Optional[float] = None,
    faults: Optional[Dict[str, Any]] = None,
    params: Optional[Dict[str, float]] = None,
) -> Scenario:
    """A Scenario from None (the built-in narrow passage), a shipped scene's name
    (:data:`SHIPPED`), a path to a scenario file, TOML text, or a Scenario; then the method,
    duration, faults and parameters applied."""
    if scenario is None:
        sc = narrow_passage()
    elif isinstance(scenario, Scenario):
        sc = scenario
    elif isinstance(scenario, str) and scenario in SHIPPED:
        sc = load_scenario(_native.shipped_scenario(scenario))
    elif isinstance(scenario, (str, os.PathLike)):
        sc = load_scenario(scenario)
    else:
        raise TypeError(
            f"scenario: expected None, a scene name {SHIPPED}, a path, TOML text or a "
            f"phaseswarm.Scenario, got {type(scenario).__name__}"
        )
    if method is not None:
        sc = sc.with_method(method)
    if duration is not None:
        sc = sc.with_duration(float(duration))
    if faults:
        sc = sc.with_faults(dict(faults))
    if params:
        sc = sc.with_params(**params)
    return sc


@dataclass
class RewardWeights:
    """Weights of the default reward (see :func:`default_reward`)."""

    #: per metre the swarm centre comes closer to the target in a step (shared by all robots)
    progress: float = 1.0
    #: once, when the swarm arrives and stays (shared by all robots)
    arrive: float = 10.0
    #: per newton of the safety layer's intervention ‖u* − û‖ of the robot itself, per step
    intervention: float = 0.01


@dataclass
class StepFacts:
    """What a reward function gets after each step."""

    center_distance_before: float
    center_distance: float
    #: ‖u_i − û_i‖ per robot (N,), newtons: how much the CBF-QP changed each nominal input
    intervention: np.ndarray
    arrived: bool
    sim: Simulation = field(repr=False)


def default_reward(facts: StepFacts, w: RewardWeights) -> np.ndarray:
    """Per-robot reward (N,): ``w.progress · (d_before − d_after)`` (the centre's progress, m)
    ``+ w.arrive · [arrived and stayed this step] − w.intervention · ‖u_i − û_i‖``."""
    shared = w.progress * (facts.center_distance_before - facts.center_distance)
    if facts.arrived:
        shared += w.arrive
    return (shared - w.intervention * facts.intervention).astype(np.float64)


RewardFn = Callable[[StepFacts], np.ndarray]


class SwarmEpisode:
    """One episode of a scenario, stepped with everybody's nominal input at once."""

    def __init__(
        self,
        scenario: Scenario,
        *,
        neighbors: int = 6,
        obstacles: int = 2,
        max_input: float = DEFAULT_MAX_INPUT,
        jitter: float = 0.1,
        hold: float = 30.0,
        reward: Union[None, RewardWeights, Dict[str, float], RewardFn] = None,
        threads: int = 1,
    ) -> None:
        if not (np.isfinite(max_input) and max_input > 0):
            raise ValueError(f"max_input: must be a finite number > 0 (N), got {max_input}")
        if not (np.isfinite(jitter) and jitter >= 0):
            raise ValueError(f"jitter: must be a finite number >= 0 (m), got {jitter}")
        if not (np.isfinite(hold) and hold >= 0):
            raise ValueError(f"hold: must be a finite number >= 0 (s), got {hold}")
        for name, v in (("neighbors", neighbors), ("obstacles", obstacles)):
            if int(v) != v or v < 0:
                raise ValueError(f"{name}: must be an integer >= 0, got {v}")
        self.base = scenario
        self.neighbors = int(neighbors)
        self.obstacles = int(obstacles)
        self.max_input = float(max_input)
        self.jitter = float(jitter)
        self.hold = float(hold)
        self.threads = int(threads)
        if reward is None:
            reward = RewardWeights()
        elif isinstance(reward, dict):
            reward = RewardWeights(**reward)
        if isinstance(reward, RewardWeights):
            weights = reward
            self.reward_fn: RewardFn = lambda facts: default_reward(facts, weights)
            self.weights: Optional[RewardWeights] = weights
        elif callable(reward):
            self.reward_fn = reward
            self.weights = None
        else:
            raise TypeError("reward: RewardWeights, a dict of its fields, or a callable(StepFacts)")
        self.n = scenario.n_robots
        self.obs_dim = 8 + 5 * self.neighbors + 3 * self.obstacles
        self.target = np.asarray(scenario.target, dtype=np.float64)
        self.target_radius = float(scenario.target_radius)
        self.tc = float(scenario.params["tc"])
        self.sim: Optional[Simulation] = None
        self.inside_since: Optional[float] = None
        self.arrived = False

    def reset(self, seed: int) -> None:
        sc = self.base.with_seed(int(seed))
        if self.jitter > 0:
            sc = sc.with_jitter(self.jitter)
        self.scenario = sc
        self.sim = Simulation(sc, threads=self.threads)
        self.inside_since = None
        self.arrived = False

    def center_distance(self) -> float:
        c = self.sim.positions.mean(axis=0)
        return float(np.hypot(*(c - self.target)))

    def observations(self) -> np.ndarray:
        return self.sim.local_observations(self.neighbors, self.obstacles)

    def state(self) -> np.ndarray:
        s = self.sim
        return np.concatenate(
            [s.positions.ravel(), s.velocities.ravel(), np.cos(s.phases), np.sin(s.phases)]
        ).astype(np.float32)

    @property
    def state_dim(self) -> int:
        return 6 * self.n

    def clip(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64).reshape(self.n, 2)
        if not np.all(np.isfinite(u)):
            raise ValueError("actions: every nominal input must be finite")
        return np.clip(u, -self.max_input, self.max_input)

    def step(self, u: np.ndarray):
        """One control step with nominal inputs ``u`` (N × 2, clipped to the bounds); returns
        (rewards (N,), terminated, truncated)."""
        before = self.center_distance()
        running = self.sim.step(nominal=self.clip(u))
        return self.after_step(before, running)

    def after_step(self, before: float, running: bool):
        s = self.sim
        after = self.center_distance()
        t = s.time
        arrived_now = False
        if after <= self.target_radius:
            if self.inside_since is None:
                self.inside_since = t
            if not self.arrived and t - self.inside_since >= self.hold - 1e-9:
                self.arrived = arrived_now = True
        else:
            self.inside_since = None
        intervention = np.linalg.norm(s.inputs - s.nominal_inputs, axis=1)
        facts = StepFacts(before, after, intervention, arrived_now, s)
        rewards = np.asarray(self.reward_fn(facts), dtype=np.float64).reshape(self.n)
        terminated = self.arrived
        truncated = (not running) and not terminated
        return rewards, terminated, truncated, intervention


def render_rgb(scenario: Scenario, frames, width: int = 640, height: int = 480) -> np.ndarray:
    """The last of ``frames`` ((t, positions, velocities, phases, inputs) tuples) drawn by
    phaseswarm's animation renderer: uint8 (height, width, 3)."""
    return _native.render_rgb(scenario, list(frames), width, height)
