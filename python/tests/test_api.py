"""Shapes, dtypes, scenario changes, errors for bad input, the QP on its own."""

from __future__ import annotations

import numpy as np
import pytest

import phaseswarm as ps
from conftest import crowd_toml


@pytest.fixture()
def sc():
    return ps.narrow_passage().with_duration(10.0)


def test_arrays_have_the_documented_shapes_and_dtypes(sc):
    sim = ps.Simulation(sc)
    n = sc.n_robots
    assert sim.step() is True
    for name in ("positions", "velocities", "inputs", "nominal_inputs"):
        a = getattr(sim, name)
        assert a.shape == (n, 2) and a.dtype == np.float64, name
    assert sim.phases.shape == (n,) and sim.phases.dtype == np.float64
    assert sim.qp_status.shape == (n,) and set(sim.qp_status) <= {"solved", "relaxed"}
    assert sim.relaxations.shape == (n,)
    assert sim.time == pytest.approx(sc.params["tc"]) and sim.step_index == 1
    assert isinstance(sim.metrics, dict) and sim.metrics["steps"] == 1
    assert sim.diagnosis is None
    # Copies: writing to one does not move the robots.
    p = sim.positions
    p[:] = 0.0
    assert not np.array_equal(sim.positions, p)


def test_stepping_by_hand_ends_where_run_ends(sc):
    sim = ps.Simulation(sc)
    steps = 0
    while sim.step():
        steps += 1
    assert steps == sc.steps and sim.finished
    assert sim.step() is False and sim.step_index == sc.steps  # finished: nothing moves
    summary = ps.run(sc).summary
    for k, v in sim.metrics.items():
        assert v == summary[k], k
    for k, v in sim.diagnosis.items():
        assert v == summary[k], k
    # n steps at once are the same steps.
    sim2 = ps.Simulation(sc)
    sim2.step(sc.steps + 10)
    np.testing.assert_array_equal(sim2.positions, sim.positions)


def test_scenario_changes_are_copies(sc):
    a = sc.with_params(gamma=3.0, r_s=0.7).with_method("cbf").with_seed(4).with_jitter(0.1)
    assert a.params["gamma"] == 3.0 and a.params["r_s"] == 0.7
    assert (a.method, a.seed, a.jitter) == ("cbf", 4, 0.1)
    assert sc.params["gamma"] != 3.0 and sc.method == "cbf-cos" and sc.jitter == 0.0
    assert not np.array_equal(a.positions, sc.positions)  # jittered
    assert ps.load_scenario(a.to_toml()) == a
    assert "cbf" in ps.method_names() and "gamma" in ps.param_names()


def test_with_numerics_is_a_copy_that_reaches_the_run_and_the_file(sc):
    f = sc.with_numerics("fast")
    assert (f.numerics, sc.numerics) == ("fast", "exact")
    assert ps.load_scenario(f.to_toml()) == f and 'numerics = "fast"' in f.to_toml()
    assert "numerics" not in sc.to_toml()
    assert ps.run(f).summary["numerics"] == "fast"
    assert "numerics" not in ps.run(sc).summary
    with pytest.raises(ValueError, match="unknown numerics"):
        sc.with_numerics("quick")


def test_bad_toml_is_a_scenario_error_with_file_line_and_key(tmp_path):
    text = crowd_toml().replace("cruise_speed = 0.1", "cruise_speed = -0.1")
    line = text.splitlines().index("cruise_speed = -0.1") + 1
    with pytest.raises(ps.ScenarioError) as e:
        ps.load_scenario(text)
    assert (e.value.line, e.value.key, e.value.origin) == (line, "leader.cruise_speed", "<string>")
    assert str(e.value).startswith(f"<string>:{line}: leader.cruise_speed: ")
    assert isinstance(e.value, ValueError) and isinstance(e.value, ps.PhaseswarmError)
    # A file: the message names it, as the CLI does.
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("version = 1", "version = 1\nbogus = 3"), encoding="utf-8")
    with pytest.raises(ps.ScenarioError, match=r"bad\.toml:3: bogus: "):
        ps.load_scenario(path)
    with pytest.raises(ps.ScenarioError, match="cannot read the scenario file"):
        ps.load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ps.ScenarioError, match="TOML"):
        ps.load_scenario("version = 1\n[field\n")


def test_bad_changes_are_errors(sc):
    # The call and the key are named, not a file and line the user never touched.
    with pytest.raises(ps.ScenarioError, match=r"^with_params: params\.gamma: ") as e:
        sc.with_params(gamma=-1.0)
    assert (e.value.origin, e.value.line, e.value.key) == ("with_params", None, "params.gamma")
    with pytest.raises(ps.ScenarioError, match="params.nope"):
        sc.with_params(nope=1.0)
    with pytest.raises(ps.ScenarioError, match=r"^with_params: params\.gama: .*did you mean `gamma`\?"):
        sc.with_params(gama=3)
    with pytest.raises(ValueError, match="not a number"):
        sc.with_params(gamma="fast")
    with pytest.raises(ps.ScenarioError, match=r'^with_method: method: unknown method "cbff"') as e:
        sc.with_method("cbff")
    assert (e.value.origin, e.value.key) == ("with_method", "method")
    with pytest.raises(ps.ScenarioError, match=r"^with_leader: leader\.index: .*robot index"):
        sc.with_leader(1.5)
    for j in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="finite number >= 0"):
            sc.with_jitter(j)
    with pytest.raises(ps.ScenarioError, match="duration"):
        sc.with_duration(0.0)
    with pytest.raises(OverflowError):
        sc.with_seed(-1)


@pytest.mark.parametrize(
    "bad,match",
    [
        (np.zeros((3, 2)), r"shape \(20, 2\).*got shape \(3, 2\)"),
        (np.zeros((20, 3)), r"got shape \(20, 3\)"),
        (np.zeros(40), r"got shape \(40,\)"),
        ([["a", "b"]] * 20, "not an array of numbers"),
    ],
)
def test_a_wrong_nominal_is_a_value_error(sc, bad, match):
    sim = ps.Simulation(sc)
    with pytest.raises(ValueError, match=match):
        sim.step(nominal=bad)
    assert sim.step_index == 0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_nominal_is_a_value_error(sc, bad):
    sim = ps.Simulation(sc)
    u = np.zeros((sc.n_robots, 2))
    u[7, 1] = bad
    with pytest.raises(ValueError, match="row 7 is"):
        sim.step(nominal=u)
    assert sim.step_index == 0
    with pytest.raises(ValueError, match="one step at a time"):
        sim.step(3, nominal=np.zeros((sc.n_robots, 2)))


def test_nominal_accepts_lists_ints_and_strided_arrays(sc):
    n = sc.n_robots
    runs = []
    for u in (np.zeros((n, 2)), [[0, 0]] * n, np.zeros((n, 4))[:, ::2], np.zeros((2, n)).T):
        sim = ps.Simulation(sc)
        sim.step(nominal=u)
        runs.append(sim.positions)
        np.testing.assert_array_equal(sim.nominal_inputs, np.zeros((n, 2)))
    for p in runs[1:]:
        np.testing.assert_array_equal(p, runs[0])


def test_the_own_nominal_input_reproduces_the_plain_step(sc):
    plain, byo = ps.Simulation(sc), ps.Simulation(sc)
    for _ in range(40):
        # A copy learns this step's Eq. (14) inputs; byo gets them as its own.
        probe = ps.Simulation(sc)
        probe.step(plain.step_index + 1)
        plain.step()
        np.testing.assert_array_equal(probe.positions, plain.positions)
        byo.step(nominal=plain.nominal_inputs)
        np.testing.assert_array_equal(byo.positions, plain.positions)
        np.testing.assert_array_equal(byo.inputs, plain.inputs)
    assert byo.metrics == plain.metrics


def test_project_is_the_exact_projection():
    # One problem: project (1, 1) onto x <= 0.5.
    u, status, t = ps.project([1.0, 1.0], [[1.0, 0.0]], [0.5])
    np.testing.assert_array_equal(u, [0.5, 1.0])
    assert (status, t) == ("solved", 0.0)
    # Batched, with zero-normal padding rows ignored; onto the corner x <= 0.2, y <= 0.2.
    r = 5
    a = np.tile([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], (r, 1, 1))
    b = np.tile([0.2, 0.2, -1.0], (r, 1))
    u, status, t = ps.project(np.ones((r, 2)), a, b)
    np.testing.assert_array_equal(u, np.full((r, 2), 0.2))
    assert list(status) == ["solved"] * r
    # Infeasible: x <= -1 and -x <= -1 (x >= 1): relaxed by t* = 1, to x = 0.
    u, status, t = ps.project([3.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]], [-1.0, -1.0])
    assert status == "relaxed" and t == pytest.approx(1.0)
    assert u[0] == pytest.approx(0.0, abs=1e-8) and u[1] == 0.0


def test_project_rejects_bad_shapes_and_nan():
    with pytest.raises(ValueError, match="expected u_hat"):
        ps.project(np.ones((3, 2)), np.ones((2, 1, 2)), np.ones((3, 1)))
    with pytest.raises(ValueError, match="A: the value at index"):
        ps.project([0.0, 0.0], [[np.nan, 0.0]], [1.0])
    with pytest.raises(ValueError, match="u_hat"):
        ps.project([0.0, np.inf], [[1.0, 0.0]], [1.0])


def test_cbf_filter_matches_the_simulation(sc):
    sim = ps.Simulation(sc)
    sim.step(30)
    x, v = sim.positions, sim.velocities
    target = np.array(sc.target)
    u_hat = 3.0 * (target - x)
    u, status, t = ps.cbf_filter(sc, x, v, u_hat)
    assert u.shape == (sc.n_robots, 2) and status.shape == (sc.n_robots,)
    # The simulation's own filter on the same state and nominal input decides the same inputs.
    sim.step(nominal=u_hat)
    np.testing.assert_allclose(sim.inputs, u, rtol=0, atol=1e-12)
    assert not np.array_equal(u, u_hat)
    with pytest.raises(ValueError, match="velocities"):
        ps.cbf_filter(sc, x, v[:3], u_hat)


def test_with_faults_goes_through_the_one_setter_and_reaches_the_run(sc):
    f = sc.with_faults(
        {"failures.robots": [4, 7], "failures.time": 2.0, "faults.failures.mode": "stop"}
    )
    s = ps.run(f).summary
    assert s["robots_failed"] == 2 and s["first_failure_time"] == 2.0
    assert s["success_rule"] == "running-robots"
    assert "robots_failed" not in ps.run(sc).summary  # off: no fault fields
    # An input limit holds in every step (the 64-gon inscribed in the disc).
    sim = ps.Simulation(sc.with_faults({"input_limit.u_max": 2.0, "input_limit.shape": "box"}))
    for _ in range(200):
        sim.step()
        assert np.abs(sim.inputs).max() <= 2.0 + 1e-9
    with pytest.raises(ps.ScenarioError, match=r"faults\.noise\.colour"):
        sc.with_faults({"noise.colour": 1.0})
    with pytest.raises(ps.ScenarioError, match=r"faults\.noise\.model"):
        sc.with_faults({"noise.model": "pink"})
    with pytest.raises(ps.ScenarioError, match=r"^with_faults: faults\.noise\.position\.a: unknown fault key"):
        sc.with_faults({"noise.position": {"a": 1}})
    with pytest.raises(ps.ScenarioError, match=r"^with_faults: faults\.noise\.position: .*expected a number"):
        sc.with_faults({"noise": {"position": object()}})


def test_with_faults_accepts_the_nested_form_of_the_tables(sc):
    nested = sc.with_faults({"noise": {"model": "uniform", "position": 0.01}, "messages": {"loss": 0.1}})
    dotted = sc.with_faults({"noise.model": "uniform", "noise.position": 0.01, "faults.messages.loss": 0.1})
    assert nested == dotted and nested != sc
    assert nested.to_toml() == dotted.to_toml()
    with pytest.raises(ps.ScenarioError, match=r"faults\.noise\.colour"):
        sc.with_faults({"noise": {"colour": 1.0}})


def test_repr_shows_changed_parameters_and_faults(sc):
    assert "params=" not in repr(sc) and "faults=" not in repr(sc)
    r = repr(sc.with_params(gamma=3.0).with_faults({"noise": {"model": "uniform", "position": 0.01}}))
    assert "params={gamma=3" in r, r
    assert "faults={" in r and "noise.position=0.01" in r, r


def test_step_counts_must_be_whole_and_not_negative(sc):
    sim = ps.Simulation(sc)
    for bad in (-1, -(2**70)):
        with pytest.raises(ValueError, match=">= 0"):
            sim.step(bad)
    with pytest.raises(TypeError):
        sim.step(1.5)
    assert sim.step(0) and sim.step_index == 0


def test_run_is_run_to_end(sc):
    a, b = ps.Simulation(sc.with_duration(2.0)), ps.Simulation(sc.with_duration(2.0))
    a.run()
    b.run_to_end()
    assert a.finished and b.finished and a.step_index == b.step_index
    np.testing.assert_array_equal(a.positions, b.positions)


def test_run_rejects_zero_threads(sc, tmp_path):
    with pytest.raises(ValueError, match="threads = 0: must be at least 1"):
        ps.run(sc, threads=0, out=tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_grown_passage_and_leader_placement():
    big = ps.narrow_passage(robots=150)
    assert big.n_robots == 150 and big.duration == 600.0
    assert ps.narrow_passage(robots=20, gap=2.5).n_robots == 20
    with pytest.raises(ValueError, match="robots: at least one robot"):
        ps.narrow_passage(robots=0)
    with pytest.raises(ValueError, match="gap: must be between 0 and 16 m"):
        ps.narrow_passage(gap=16.0)
    sc = ps.narrow_passage()
    back = sc.with_leader("back")
    assert back.leader != sc.leader == 0
    assert sc.with_leader(3).leader == 3
    with pytest.raises(ValueError, match="expected front, middle, back or a robot index"):
        sc.with_leader("left")


def test_stop_when_decided_ends_at_the_check_with_the_full_verdict():
    sc = ps.narrow_passage().with_method("cbf")  # arrives and stays: checked at 94.94 s of 200
    full = ps.run(sc, trajectories=False).summary
    assert (full["ended"], full["simulated_s"]) == ("duration", sc.duration)
    decided = ps.run(sc, trajectories=False, stop_when_decided=True).summary
    assert decided["ended"] == "decided"
    assert decided["simulated_s"] == pytest.approx(full["hold_check_time"])
    for k in ("arrived_and_stayed", "failure_mode", "hold_check_time", "success_time"):
        assert decided[k] == full[k], k
    assert decided["min_pair_distance"] >= full["min_pair_distance"]
    # Stepping by hand stops at the same step; off by default, and False keeps it off.
    sim = ps.Simulation(sc, stop_when_decided=True)
    sim.run()
    assert sim.finished and sim.step_index == decided["steps"] < sc.steps
    assert sim.metrics["ended"] == "decided"
    assert ps.Simulation(sc).metrics["ended"] == "duration"
    off = ps.run(sc, trajectories=False, stop_when_decided=False).summary
    assert off["steps"] == full["steps"] == sc.steps
    # A run that does not arrive and stay is not stopped.
    cos = ps.run(ps.narrow_passage(), trajectories=False, stop_when_decided=True).summary
    assert cos["ended"] == "duration" and cos["arrived_and_stayed"] is False


def test_run_reports_the_flow_through_the_gap():
    out = ps.run(ps.narrow_passage().with_method("cbf-robust"), trajectories=False)
    gate = out.summary["gate"]
    assert gate["crossed"] == 20 and gate["lanes"] == 3
    times = [t for t in gate["crossing_times"] if t is not None]
    assert len(times) == 20 and gate["first_time"] == min(times) and gate["last_time"] == max(times)
    assert gate["bound"] == pytest.approx(3 * gate["speed"] / 0.8)
    assert 0 < gate["flow"] < gate["bound"]
