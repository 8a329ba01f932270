"""The PettingZoo and Gymnasium environments: the ecosystems' own API checks
(``parallel_api_test``, ``parallel_seed_test``, ``check_env``), the safety layer under random
actions, the observation layout, rewards, termination, truncation, the vector environment
against single environments, and errors."""

from __future__ import annotations

import numpy as np
import pytest

import phaseswarm as ps

pettingzoo = pytest.importorskip("pettingzoo", reason="pip install 'phaseswarm[env]'")
gymnasium = pytest.importorskip("gymnasium", reason="pip install 'phaseswarm[env]'")

from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

import phaseswarm.gymnasium as psg  # noqa: E402
from phaseswarm.pettingzoo import parallel_env  # noqa: E402


def short_env(**kw):
    return parallel_env(duration=kw.pop("duration", 4.0), **kw)


def pair_min(p: np.ndarray) -> float:
    d = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1))
    d[np.diag_indices(len(p))] = np.inf
    return float(d.min())


def test_pettingzoo_parallel_api_test():
    parallel_api_test(short_env(), num_cycles=300)


def test_pettingzoo_parallel_seed_test():
    parallel_seed_test(lambda: short_env(), num_cycles=100)


def test_gymnasium_check_env_on_every_registered_id():
    from gymnasium.utils.env_checker import check_env

    assert set(psg.ENV_IDS) <= set(gymnasium.registry)
    for env_id in psg.ENV_IDS:
        env = gymnasium.make(env_id, duration=1.0)
        check_env(env.unwrapped, skip_render_check=True)
        env.close()


def test_random_policies_keep_the_safety_distances():
    env = parallel_env(duration=12.0, max_input=10.0)
    env.reset(seed=3)
    sc = env.simulation.scenario
    r_s, r_so = sc.params["r_s"], sc.params["r_so"]
    rng = np.random.default_rng(0)
    steps = 0
    while env.agents:
        # A large random push every step: far more aggressive than the methods' own inputs.
        env.step({a: rng.uniform(-10, 10, 2) for a in env.agents})
        steps += 1
        assert pair_min(env.simulation.positions) >= r_s - 1e-6
    # duration / Tc + 1 steps: the last one is decided and measured, not integrated (as in a run).
    assert steps == round(12.0 / sc.params["tc"]) + 1
    m = env.simulation.metrics
    assert m["min_pair_distance"] >= r_s - 1e-6
    assert m["min_obstacle_clearance"] >= r_so - 1e-6
    # The same pushes without the safety layer (method forces) do break r_s.
    env = parallel_env(method="forces", duration=12.0)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    while env.agents:
        env.step({a: rng.uniform(-10, 10, 2) for a in env.agents})
    assert env.simulation.metrics["min_pair_distance"] < r_s - 1e-3


def test_observation_layout_is_the_documented_one():
    env = parallel_env(neighbors=3, obstacles=2)
    obs, _ = env.reset(seed=0)
    sim = env.simulation
    sc = sim.scenario
    r_v = sc.params["r_v"]
    assert env.observation_space("robot_0").shape == (8 + 5 * 3 + 3 * 2,)
    for _ in range(30):
        obs, *_ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    p, v, phi = sim.positions, sim.velocities, sim.phases
    leader = sc.leader
    for i in range(sc.n_robots):
        o = obs[f"robot_{i}"]
        assert o.dtype == np.float32
        np.testing.assert_allclose(o[0:2], v[i], rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(o[2:4], [np.cos(phi[i]), np.sin(phi[i])], atol=1e-6)
        assert o[4] == (1.0 if i == leader else 0.0)
        sees_leader = i == leader or np.hypot(*(p[leader] - p[i])) <= r_v
        assert o[7] == (1.0 if sees_leader else 0.0)
        if sees_leader:
            assert abs(np.hypot(o[5], o[6]) - 1.0) < 1e-5
        d = np.hypot(*(p - p[i]).T)
        d[i] = np.inf
        near = np.argsort(d, kind="stable")
        within = [j for j in near if d[j] <= r_v][:3]
        for slot in range(3):
            block = o[8 + 5 * slot : 13 + 5 * slot]
            if slot < len(within):
                j = within[slot]
                np.testing.assert_allclose(block[0:2], p[j] - p[i], atol=1e-5)
                np.testing.assert_allclose(block[2:4], v[j] - v[i], atol=1e-5)
                assert block[4] == 1.0
            else:
                assert np.all(block == 0.0)
        obst = o[23:]
        for slot in range(2):
            b = obst[3 * slot : 3 * slot + 3]
            assert b[2] in (0.0, 1.0)
            if b[2] == 1.0:
                assert np.hypot(b[0], b[1]) <= r_v + 1e-5
    s = env.state()
    assert s.shape == env.state_space.shape == (6 * sc.n_robots,)
    np.testing.assert_allclose(s[: 2 * sc.n_robots], p.ravel().astype(np.float32))


def test_rewards_are_progress_bonus_and_intervention():
    env = parallel_env(reward={"progress": 2.0, "arrive": 0.0, "intervention": 0.5})
    env.reset(seed=1)
    sim = env.simulation
    target = np.array(sim.scenario.target)
    seen = 0.0
    for _ in range(40):
        before = np.hypot(*(sim.positions.mean(0) - target))
        # Everybody pushed towards the centre: the CBF-QP has to hold them apart.
        u = 10.0 * (sim.positions.mean(0) - sim.positions)
        _, rew, _, _, infos = env.step({a: u[i] for i, a in enumerate(env.possible_agents)})
        after = np.hypot(*(sim.positions.mean(0) - target))
        interv = np.linalg.norm(sim.inputs - sim.nominal_inputs, axis=1)
        for i, a in enumerate(env.possible_agents):
            assert rew[a] == pytest.approx(2.0 * (before - after) - 0.5 * interv[i], abs=1e-12)
            assert infos[a]["intervention"] == pytest.approx(interv[i])
        seen = max(seen, interv.max())
    assert seen > 0.1  # the safety layer did intervene, and the reward charged it
    # A callable reward.
    env = parallel_env(reward=lambda f: np.full(f.intervention.shape, 7.0))
    env.reset(seed=1)
    _, rew, *_ = env.step({a: np.zeros(2) for a in env.agents})
    assert set(rew.values()) == {7.0}


def test_arrive_and_stay_terminates_with_the_bonus():
    from conftest import crowd_toml

    # An open field (no wall); hold = 1 s: one second with the centre inside ends the episode.
    env = parallel_env(
        ps.load_scenario(crowd_toml(n=12, duration=120.0)),
        hold=1.0,
        reward={"progress": 0.0, "arrive": 10.0, "intervention": 0.0},
    )
    env.reset(seed=0)
    sim = env.simulation
    target = np.array(sim.scenario.target)
    total = 0.0
    while env.agents:
        # Drive every robot towards the target; the CBF-QP keeps them apart.
        u = 2.0 * (target - sim.positions) - 2.0 * sim.velocities
        _, rew, term, trunc, _ = env.step({a: u[i] for i, a in enumerate(env.possible_agents)})
        total += rew["robot_0"]
        if any(term.values()):
            assert all(term.values()) and not any(trunc.values())
            break
    assert total == 10.0
    assert np.hypot(*(sim.positions.mean(0) - target)) <= sim.scenario.target_radius


def test_truncation_at_the_duration_and_step_after_the_end():
    env = short_env(duration=0.1)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, term, trunc, _ = env.step({a: np.zeros(2) for a in env.agents})
        steps += 1
    assert steps == 6 and all(trunc.values()) and not any(term.values())
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_scenarios_by_name_file_text_and_object_and_faults():
    from conftest import ROOT

    for sc in ["course-slalom", ROOT / "scenarios" / "narrow-passage.toml", ps.narrow_passage()]:
        env = parallel_env(sc, duration=0.1)
        env.reset(seed=0)
        assert env.simulation.scenario.method == "cbf-robust"
    env = parallel_env(faults={"failures.count": 2, "failures.time": 0.0}, duration=1.0)
    env.reset(seed=0)
    for _ in range(3):
        env.step({a: np.ones(2) for a in env.agents})
    assert (env.simulation.qp_status == "failed").sum() == 2


def test_bad_options_are_clear_errors():
    with pytest.raises(ValueError, match="max_input"):
        parallel_env(max_input=-1)
    with pytest.raises(ValueError, match="neighbors"):
        parallel_env(neighbors=-2)
    with pytest.raises(ValueError):
        parallel_env(method="nope")
    with pytest.raises(TypeError, match="scenario"):
        parallel_env(scenario=3.5)
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env(render_mode="human")
    env = parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step({a: np.array([np.nan, 0.0]) for a in env.agents})
    with pytest.raises(KeyError, match="robot_99"):
        env.step({"robot_99": np.zeros(2)})


def test_render_rgb_array_uses_the_projects_renderer():
    env = parallel_env(render_mode="rgb_array", duration=0.2)
    env.reset(seed=0)
    env.step({a: np.zeros(2) for a in env.agents})
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (480, 640, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10
    genv = gymnasium.make("phaseswarm/NarrowPassage-v0", render_mode="rgb_array", duration=0.2)
    genv.reset(seed=0)
    assert genv.render().shape == (480, 640, 3)


def test_vector_env_matches_single_envs_and_autoresets():
    n_envs = 3
    venv = psg.PhaseswarmVectorEnv(n_envs, duration=0.2, threads=2)
    singles = [psg.PhaseswarmEnv(duration=0.2) for _ in range(n_envs)]
    obs, _ = venv.reset(seed=10)
    assert obs.shape == (n_envs, 20, 44) and obs.dtype == np.float32
    for e, env in enumerate(singles):
        o, _ = env.reset(seed=10 + e)
        np.testing.assert_array_equal(obs[e], o)
    rng = np.random.default_rng(5)
    for k in range(11):
        acts = rng.uniform(-5, 5, (n_envs, 20, 2)).astype(np.float32)
        obs, rew, term, trunc, infos = venv.step(acts)
        for e, env in enumerate(singles):
            o, r, te, tr, _ = env.step(acts[e])
            np.testing.assert_array_equal(obs[e], o)
            assert rew[e] == pytest.approx(r, abs=1e-12)
            assert (term[e], trunc[e]) == (te, tr)
        assert trunc.all() == (k == 10)  # 0.2 s: 10 steps + the last one
    # The step after the end resets (NEXT_STEP autoreset): reward 0, fresh episode.
    obs, rew, term, trunc, _ = venv.step(np.zeros((n_envs, 20, 2), np.float32))
    assert not trunc.any() and np.all(rew == 0)
    assert all(s.step_index == 0 for s in venv._sims())
    v2 = gymnasium.make_vec("phaseswarm/NarrowPassage-v0", num_envs=2, duration=0.1)
    o, _ = v2.reset(seed=0)
    assert o.shape == (2, 20, 44)


def test_batch_functions_reject_bad_input():
    from phaseswarm import _phaseswarm as native

    a = ps.Simulation(ps.narrow_passage())
    with pytest.raises(ValueError, match="shape"):
        native.step_batch([a], np.zeros((1, 3, 2)))
    with pytest.raises(ValueError, match="given twice"):
        native.step_batch([a, a], np.zeros((2, 20, 2)))
    with pytest.raises(ValueError, match="finite"):
        native.step_batch([a], np.full((1, 20, 2), np.inf))
    with pytest.raises(ValueError, match="threads"):
        native.observe_batch([a], threads=0)
    with pytest.raises(ValueError, match="shipped"):
        native.shipped_scenario("nope")


@pytest.mark.parametrize("scene", ["narrow-passage", "course-slalom"])
def test_direct_observations_equal_the_sensor_models(scene):
    from phaseswarm import _phaseswarm as native

    env = parallel_env(scene, neighbors=8, obstacles=3, duration=3.0)
    env.reset(seed=4)
    rng = np.random.default_rng(1)
    for k in range(150):
        env.step({a: rng.uniform(-6, 6, 2) for a in env.agents})
        if k % 30 == 0:
            sims = [env.simulation]
            direct = native.observe_batch(sims, 8, 3)
            sensed = native.observe_batch(sims, 8, 3, sensed=True)
            np.testing.assert_array_equal(direct, sensed)
            assert direct[0, :, 12].sum() > 0  # neighbours were seen


def test_policy_gradient_example_runs():
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "policy_gradient.py"
    p = subprocess.run(
        [sys.executable, str(script), "--minutes", "0.02", "--envs", "2", "--horizon", "0.5",
         "--eval-seeds", "1", "--eval-duration", "5"],
        capture_output=True, text=True, timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "| learned |" in p.stdout and "| cbf-robust |" in p.stdout
