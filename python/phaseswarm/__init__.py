"""phaseswarm: a CBF-QP robot swarm simulator for Python.

The model of "Control Input Design for a Robot Swarm Maintaining Safety Distances in Crowded
Environment" (Symmetry 2021, 13(3):478, doi:10.3390/sym13030478): N disc robots, coupled
oscillators, a leader on a path, and one CBF-QP per robot per step. Built on the Rust library
crates; numpy arrays in and out.

>>> import phaseswarm as ps
>>> sc = ps.narrow_passage().with_method("cbf").with_seed(3)
>>> sim = ps.Simulation(sc)
>>> sim.step(100)                      # Eq. (14) for every robot
True
>>> u = 0.5 * (sc.target - sim.positions)  # your own nominal input, N x 2 ...
>>> sim.step(nominal=u)                # ... filtered by every robot's CBF-QP
True
>>> res = ps.run(sc)                   # a whole run: summary dict, series, trajectories
"""

from __future__ import annotations

from ._errors import PhaseswarmError, RunError, ScenarioError
from ._phaseswarm import (
    Scenario,
    Simulation,
    __version__,
    cbf_filter,
    load_scenario,
    method_names,
    narrow_passage,
    param_names,
    project,
)
from ._run import RunResult, run
from ._sweep import SweepResult, read_table, study, sweep

__all__ = [
    "PhaseswarmError",
    "RunError",
    "RunResult",
    "SweepResult",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "__version__",
    "cbf_filter",
    "load_scenario",
    "method_names",
    "narrow_passage",
    "param_names",
    "project",
    "read_table",
    "run",
    "study",
    "sweep",
]
