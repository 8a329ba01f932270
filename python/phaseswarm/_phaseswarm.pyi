"""Type stubs of the compiled module ``phaseswarm._phaseswarm`` (re-exported by ``phaseswarm``).

Equation numbers are those of "Control Input Design for a Robot Swarm Maintaining Safety
Distances in Crowded Environment", Symmetry 2021, 13(3):478.
"""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
StrArray = npt.NDArray[np.str_]

__version__: str

class Scenario:
    """A scenario: parameters, method, robots, obstacles, leader path, target, duration, seed.

    Immutable: the ``with_*`` methods return changed copies, validated again; each setting goes
    through the setter of the CLI's ``--set`` and a sweep's settings, and their errors are
    :class:`phaseswarm.ScenarioError` naming the call (``with_params``, ``with_method``, ...) or
    the file and line, and the key, as the CLI's. The repr shows parameters that differ from
    Table 1 and the fault keys set.
    """

    def with_params(self, **params: float) -> "Scenario":
        """A copy with model parameters changed by name (``gamma=3.0``, ``r_s=0.7``; the names
        of a scenario file's ``[params]``, see :func:`param_names`). Unknown names and values
        out of range raise ScenarioError (origin ``with_params``, key ``params.NAME``; a
        misspelt name gets a suggestion)."""
    def with_faults(self, faults: Dict[str, Any]) -> "Scenario":
        """A copy with fault models changed (docs/faults.md), keys as in a scenario file's
        ``[faults]`` tables, nested (``{"noise": {"model": "uniform", "position": 0.03}}``) or
        dotted (``{"noise.position": 0.03, "messages.loss": 0.1}``; a leading ``faults.`` is
        allowed). Values: numbers, strings, booleans, lists of numbers. A wrong key or value
        raises ScenarioError (origin ``with_faults``, key ``faults.KEY``)."""
    def with_method(self, method: str) -> "Scenario":
        """A copy with another method (see :func:`method_names`); ScenarioError (a ValueError;
        origin ``with_method``, key ``method``) when unknown."""
    def with_numerics(self, numerics: str) -> "Scenario":
        """A copy with ``exp``/``atan2`` computed ``"exact"`` (the default, the platform maths
        library) or ``"fast"`` (fewer instructions, different bits; docs/fast-math.md);
        ScenarioError (a ValueError; key ``numerics``) when unknown."""
    def with_seed(self, seed: int) -> "Scenario":
        """A copy with another seed (jitter and ``cbf-perturb``'s perturbations); seed >= 0."""
    def with_jitter(self, jitter: float) -> "Scenario":
        """A copy whose start positions move by a uniform draw in ±jitter m per coordinate,
        seeded by the seed (redrawn until the layout is safe); jitter finite and >= 0, else
        ScenarioError (key ``robots.jitter``)."""
    def with_duration(self, duration: float) -> "Scenario":
        """A copy with another simulated duration (s, finite, at least one control period);
        else ScenarioError (key ``duration``)."""
    def to_toml(self) -> str:
        """The resolved scenario as a scenario file that reads back exactly
        (``load_scenario(s.to_toml()) == s``); what the CLI writes as scenario.resolved.toml."""
    @property
    def name(self) -> str: ...
    @property
    def method(self) -> str: ...
    @property
    def numerics(self) -> str:
        """``"exact"`` or ``"fast"`` (:meth:`with_numerics`)."""
    @property
    def seed(self) -> int: ...
    @property
    def jitter(self) -> float:
        """Jitter amplitude (m)."""
    @property
    def duration(self) -> float:
        """Simulated duration (s)."""
    @property
    def steps(self) -> int:
        """Control steps of a run: duration / Tc."""
    @property
    def n_robots(self) -> int: ...
    @property
    def leader(self) -> int:
        """Index of the leader."""
    @property
    def positions(self) -> FloatArray:
        """Start positions (after jitter), shape (N, 2), m."""
    @property
    def waypoints(self) -> FloatArray:
        """The leader's path, shape (K, 2), m."""
    @property
    def target(self) -> Tuple[float, float]:
        """Target point (m)."""
    @property
    def target_radius(self) -> float: ...
    @property
    def params(self) -> Dict[str, float]:
        """Every model parameter by name (tc, m, k_d, r_v, ..., gamma, ...)."""
    def __eq__(self, other: object) -> bool: ...

def load_scenario(source: Union[str, "os.PathLike[str]"]) -> Scenario:
    """Read a scenario file (a path) or TOML text (a str with a newline or ``key = value``).

    Raises :class:`phaseswarm.ScenarioError` (``origin:line: key: reason``; origin is the path,
    or ``<string>`` for text) for a file that cannot be read, bad TOML, an unknown key or an
    invalid scenario.
    """

def narrow_passage(gap: Optional[float] = None) -> Scenario:
    """The built-in narrow passage: the paper's Fig. 5 scene (20 robots, cbf-cos, 200 s,
    gap 2.5 m), ``scenarios/narrow-passage.toml``; with ``gap``, the same scene with another
    gap width in (0, 16) m, centred on y = 8 (ValueError otherwise)."""

def method_names() -> List[str]:
    """forces, cbf, cbf-cos, cbf-perturb (the paper's), cbf-rhr, cbf-yield, cbf-robust."""

def param_names() -> List[str]:
    """The model parameters' names, as in a scenario file's ``[params]``."""

class Simulation:
    """A running simulation of one scenario, stepped from Python.

    Every array property is a fresh copy (float64 unless said otherwise); writing to it does
    not change the simulation. A step is sense -> decide (nominal input, CBF half-planes, QP)
    -> measure -> apply; ``inputs`` and ``nominal_inputs`` are the decisions of the last step.
    """

    def __init__(
        self, scenario: Scenario, threads: int = 1, stop_when_decided: Optional[bool] = None
    ) -> None:
        """``threads`` worker threads (default 1) decide on a thread pool; the results are
        bit-identical for any count, and more than 1 pays off only for thousands of robots.
        ``stop_when_decided=True`` finishes the run at the step where the swarm has arrived and
        stayed (the check ``hold`` s after it entered the target) instead of at duration / Tc;
        ``metrics["ended"]`` is then ``"decided"``. Default ``None``: as the scenario says (off
        unless its file sets ``stop_when_decided = true``)."""
    def step(self, n: int = 1, nominal: Optional[ArrayLike] = None) -> bool:
        """Advance ``n`` control steps; returns whether the run goes on (False once the last
        step, duration / Tc, has been measured, or a state became non-finite; further calls
        do nothing). ``n`` must be a whole number >= 0 (ValueError otherwise).

        ``nominal`` (shape (N, 2), only with ``n == 1``) replaces Eq. (14)'s nominal input û
        of every robot for this step; each robot's CBF-QP (Eq. 15, the method's half-planes)
        still filters it, so ``inputs`` is the safe input closest to ``nominal``. Under
        ``forces`` there is no filter: the input is ``nominal``. A wrong shape, a non-number
        or a NaN/inf raises ValueError and the simulation does not move.

        The GIL is released while stepping; Ctrl-C raises KeyboardInterrupt between steps,
        leaving the simulation at the step it reached.
        """
    def run_to_end(self) -> None:
        """Step until the run has finished (GIL released, Ctrl-C -> KeyboardInterrupt)."""
    def run(self) -> None:
        """The same as :meth:`run_to_end`."""
    @property
    def finished(self) -> bool: ...
    @property
    def step_index(self) -> int:
        """Current step k."""
    @property
    def time(self) -> float:
        """Current time k * Tc (s)."""
    @property
    def n_robots(self) -> int: ...
    @property
    def leader(self) -> int: ...
    @property
    def scenario(self) -> Scenario: ...
    @property
    def positions(self) -> FloatArray:
        """Shape (N, 2), m."""
    @property
    def velocities(self) -> FloatArray:
        """Shape (N, 2), m/s."""
    @property
    def phases(self) -> FloatArray:
        """Oscillator phases, shape (N,), rad (not wrapped)."""
    @property
    def inputs(self) -> FloatArray:
        """The inputs u_i of the last step (after the QP), shape (N, 2), in newtons."""
    @property
    def nominal_inputs(self) -> FloatArray:
        """The nominal inputs û_i of the last step (Eq. 14, or the caller's), shape (N, 2), in
        newtons."""
    @property
    def qp_status(self) -> StrArray:
        """Per robot: "solved", "relaxed" (infeasible, uniformly relaxed), "none" (forces) or
        "failed" (a failed robot, ``[faults.failures]``)."""
    @property
    def relaxations(self) -> FloatArray:
        """The QP relaxation t* per robot (0 unless relaxed), shape (N,)."""
    @property
    def metrics(self) -> Dict[str, Any]:
        """The metrics so far, with the names summary.json gives them: min_pair_distance(_time),
        min_obstacle_clearance(_time), success_time, stall_time, final_center_distance,
        qp_relaxed_count, max_relaxation, steps, termination, ended (``duration``, ``decided``
        or ``non-finite``), each over the steps simulated so far. The end-of-run keys
        (failure_mode, arrived_and_stayed, ...) are in :attr:`diagnosis`."""
    @property
    def diagnosis(self) -> Optional[Dict[str, Any]]:
        """Once finished: failure_mode, arrived_and_stayed and the facts behind them, with
        summary.json's keys; None while running."""
    def local_observations(self, neighbors: int = 6, obstacles: int = 2) -> Any:
        """Every robot's local observation, float32 (N, 8 + 5·neighbors + 3·obstacles): own
        velocity, cos/sin φ, leader flag, the leader's heading and a received flag, the
        nearest robots within r_v (relative position, relative velocity, mask), the nearest
        obstacle points within r_v (relative position, mask); see phaseswarm.pettingzoo."""
    @property
    def leader_heading(self) -> Tuple[float, float]:
        """The leader's direction of movement (unit vector)."""

def project(
    u_hat: ArrayLike, a: ArrayLike, b: ArrayLike
) -> Tuple[Any, Any, Any]:
    """The exact 2-D QP of Eq. (15): argmin ½‖u − û‖² subject to a_k · u <= b_k.

    Batched: ``u_hat`` (R, 2), ``a`` (R, K, 2), ``b`` (R, K) -> ``(u (R, 2), status (R,) str,
    relaxation (R,))``; one problem: (2,), (K, 2), (K,) -> ``(u (2,), status str, relaxation
    float)``. Rows with a zero normal are ignored (pad robots with fewer rows with them). An
    infeasible program is relaxed uniformly by the smallest t* (status "relaxed"). NaN/inf
    or wrong shapes raise ValueError.
    """

def cbf_filter(
    scenario: Scenario, positions: ArrayLike, velocities: ArrayLike, u_hat: ArrayLike
) -> Tuple[FloatArray, StrArray, FloatArray]:
    """The safety filter of ``scenario``'s method at a swarm state: each robot senses the
    others and the obstacles within r_v, builds its CBF half-planes (Eq. 13 per neighbour, the
    obstacle CBF) and projects ``u_hat[i]`` onto them. Shapes (N, 2); returns
    ``(u (N, 2), status (N,), relaxation (N,))``."""

def run_recorded(
    scenario: Scenario,
    trajectories: bool = True,
    threads: int = 1,
    out: Optional["os.PathLike[str]"] = None,
    stop_when_decided: Optional[bool] = None,
    force: bool = False,
) -> Dict[str, Any]:
    """The engine of :func:`phaseswarm.run`: a dict with ``summary``, ``resolved_toml``,
    ``series`` and ``trajectories`` (dicts of numpy columns); with ``out``, the run directory
    written there by ``phaseswarm run``'s writer under its output-directory policy (RunError
    for a directory it refuses; ``force`` replaces it whole)."""

def bench_rust_steps(scenario: Scenario, steps: int, nominal: Optional[ArrayLike] = None) -> float:
    """Benchmark helper: seconds for ``steps`` steps of the core loop in Rust alone."""

def step_batch(
    sims: List[Simulation], nominal: ArrayLike, threads: int = 1
) -> Tuple[Any, FloatArray, FloatArray]:
    """Step each simulation once with ``nominal[e]`` (E, N, 2) through its CBF-QPs, GIL
    released, ``threads`` threads across simulations; returns ``(running (E,) bool, centre
    (E, 2), intervention ‖u − û‖ (E, N))``. Finished simulations are not stepped."""

def observe_batch(
    sims: List[Simulation], neighbors: int = 6, obstacles: int = 2, threads: int = 1
) -> Any:
    """:meth:`Simulation.local_observations` of each simulation, float32 (E, N, D)."""

def shipped_scenario(name: str) -> str:
    """The TOML text of a shipped scene: narrow-passage, course-slalom, course-forest."""

def render_rgb(scenario: Scenario, frames: List[Any], width: int = 640, height: int = 480) -> Any:
    """The last of ``frames`` ((t, positions, velocities, phases, inputs) tuples, earlier ones
    for the trails) drawn by phaseswarm's animation renderer: uint8 (height, width, 3)."""
