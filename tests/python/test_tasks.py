"""miqd.tasks(), miqd.make(), Env and TeamPolicy against independent truth: miqd-run --list,
hand-worked coop-point dynamics, a numpy re-implementation of the team layout, and the
equality of a Python reset/act/step loop with the C++ rollout of the same team and seed."""

import math
import re
import subprocess
import sys
import threading
import types

import numpy as np
import pytest

import miqd

MUJOCO_TASKS = ["halfcheetah-2x3", "halfcheetah-6x1", "ant-2x4", "ant-4x2", "walker2d-2x3", "humanoid-9x8"]
ALL_TASKS = [t["name"] for t in miqd.tasks()]
LENGTH = 50  # episode length of the equality tests: short, so that the file stays fast

# coop-point's parameters as run::make_env builds it (env::CoopPointParams' defaults).
STEP, COST, GOAL, BOUND = 0.05, 0.01, 0.5, 1.0


def random_teams(env, n, seed, hidden=(64, 64), scale=0.2):
    rng = np.random.default_rng(seed)
    return (rng.standard_normal((n, env.team_size(hidden))) * scale).astype(np.float32)


def play(env, policy, seed):
    """One episode of `policy` by reset/act/step: the fitness and descriptor as
    env::evaluate computes them (sum of rewards in float64; mean of phi(s_1)..phi(s_T)
    summed in float64, rounded to float32), and every step's arrays."""
    obs, infos = env.reset(seed=seed)
    state = infos["agent_0"]["state"]
    fitness, feature_sum, log = 0.0, np.zeros(env.descriptor_size), []
    terminated = False
    while env.agents:
        actions = policy.act(obs)
        next_obs, rewards, terminations, truncations, infos = env.step(actions)
        assert len(set(rewards.values())) == 1, "the team's reward is shared"
        r = rewards["agent_0"]
        phi = infos["agent_0"]["features"]
        log.append(dict(obs=np.concatenate([obs[a] for a in env.possible_agents]),
                        actions=np.concatenate([np.clip(actions[a], -1, 1) for a in env.possible_agents]),
                        reward=r, state=state, next_state=infos["agent_0"]["state"],
                        next_obs=np.concatenate([next_obs[a] for a in env.possible_agents]),
                        features=phi, done=terminations["agent_0"]))
        fitness += r
        feature_sum += phi.astype(np.float64)
        terminated = terminations["agent_0"]
        obs, state = next_obs, infos["agent_0"]["state"]
    steps = len(log)
    return fitness, (feature_sum / steps).astype(np.float32), steps, terminated, log


# --- the task list ----------------------------------------------------------------------


def test_tasks_lists_miqd_run_tasks_with_their_sizes():
    tasks = miqd.tasks()
    names = [t["name"] for t in tasks]
    assert names == MUJOCO_TASKS + ["coop-point"]
    by_name = {t["name"]: t for t in tasks}
    # Sizes from env/mujoco/mamujoco.hpp's table and coop_point.hpp's documentation.
    expected = {
        "halfcheetah-2x3": ([11, 11], [3, 3], 17, 2),
        "halfcheetah-6x1": ([7] * 6, [1] * 6, 17, 2),
        "ant-2x4": ([61, 61], [4, 4], 27, 4),
        "ant-4x2": ([39] * 4, [2] * 4, 27, 4),
        "walker2d-2x3": ([11, 11], [3, 3], 17, 2),
        "humanoid-9x8": ([236, 167], [9, 8], 376, 2),
        "coop-point": ([3, 3], [1, 1], 5, 2),
    }
    for name, (obs, act, state, feet) in expected.items():
        t = by_name[name]
        sizes = (t["observation_sizes"], t["action_sizes"], t["state_size"], t["descriptor_size"])
        assert sizes == (obs, act, state, feet), name
        assert t["agents"] == len(obs)
        assert t["descriptor_lower"] == [0.0] * feet and t["descriptor_upper"] == [1.0] * feet
        # 'auto': n cells per dimension with n^d closest to 1024.
        assert t["archive_auto"] == "grid:" + "x".join([str(round(1024 ** (1 / feet)))] * feet)
        assert t["episode_length"] == 250
        assert len(t["descriptor_names"]) == feet
    assert by_name["coop-point"]["descriptor_names"] == ["mean x0", "mean x1"]
    assert by_name["halfcheetah-2x3"]["descriptor_names"] == ["foot 0 contact", "foot 1 contact"]
    # coop-point's exact bound: each of the 2 coordinates loses at most s and pays at most c.
    assert by_name["coop-point"]["lowest_step_reward"] == pytest.approx(-(STEP + COST) * 2, rel=1e-15)
    for name in MUJOCO_TASKS:
        assert isinstance(by_name[name]["lowest_step_reward"], float)


def test_tasks_match_miqd_run_list(miqd_run):
    out = subprocess.run([miqd_run, "--list"], check=True, capture_output=True, text=True).stdout
    lines = out.split("tasks (sizes per agent, in agent order):\n", 1)[1].split("\n\n", 1)[0].splitlines()
    rows = [re.split(r"\s{2,}", line.strip()) for line in lines[1:]]  # lines[0] is the header
    tasks = miqd.tasks()
    assert [r[0] for r in rows] == [t["name"] for t in tasks]
    for row, t in zip(rows, tasks):
        name, agents, obs, act, descriptor, archive, axes = row
        assert int(agents) == t["agents"], name
        assert [int(v) for v in obs.split()] == t["observation_sizes"], name
        assert [int(v) for v in act.split()] == t["action_sizes"], name
        assert int(descriptor) == t["descriptor_size"], name
        assert archive == t["archive_auto"], name
        assert axes.split(", ") == t["descriptor_names"], name


@pytest.mark.parametrize("name", ALL_TASKS)
def test_env_reports_the_task_facts(name):
    facts = {t["name"]: t for t in miqd.tasks()}[name]
    env = miqd.make(name, episode_length=LENGTH)
    n = facts["agents"]
    assert env.name == name and env.episode_length == LENGTH
    assert env.possible_agents == [f"agent_{i}" for i in range(n)]
    assert env.num_agents == env.max_num_agents == n
    assert env.agents == []  # no episode before reset()
    assert [env.observation_size(a) for a in env.possible_agents] == facts["observation_sizes"]
    assert [env.action_size(i) for i in range(n)] == facts["action_sizes"]
    assert env.state_size == facts["state_size"] and env.descriptor_size == facts["descriptor_size"]
    assert env.descriptor_names == facts["descriptor_names"]
    lower, upper = env.descriptor_bounds
    assert lower.tolist() == facts["descriptor_lower"] and upper.tolist() == facts["descriptor_upper"]
    assert env.lowest_step_reward == facts["lowest_step_reward"]
    for a in env.possible_agents:
        low, high = env.action_bounds(a)
        assert low.dtype == high.dtype == np.float32
        assert low.tolist() == [-1.0] * env.action_size(a) and high.tolist() == [1.0] * env.action_size(a)
        olow, ohigh = env.observation_bounds(a)
        assert olow.shape == ohigh.shape == (env.observation_size(a),) and olow.dtype == np.float32
        assert np.all(olow < ohigh)
    if name != "coop-point":
        assert np.all(np.isneginf(olow)) and np.all(np.isposinf(ohigh))


def test_make_defaults_to_miqd_runs_episode_length():
    assert miqd.make("coop-point").episode_length == 250
    assert miqd.Env("coop-point", 7).episode_length == 7
    assert "coop-point" in repr(miqd.make("coop-point"))


def mlp_size(sizes):
    return sum(o * (i + 1) for i, o in zip(sizes[:-1], sizes[1:]))


@pytest.mark.parametrize("name", ["halfcheetah-2x3", "humanoid-9x8", "coop-point"])
@pytest.mark.parametrize("hidden", [(64, 64), (), (5,), (8, 3, 2)])
def test_team_size_is_the_sum_of_the_agents_mlps(name, hidden):
    env = miqd.make(name, episode_length=LENGTH)
    expected = sum(mlp_size([env.observation_size(a), *hidden, env.action_size(a)]) for a in env.possible_agents)
    assert env.team_size(hidden) == expected
    if hidden == (64, 64):
        assert env.team_size() == expected
    assert miqd.TeamPolicy(env, np.zeros(expected, np.float32), hidden).num_parameters == expected


# --- a Python loop is the C++ rollout ----------------------------------------------------


@pytest.mark.parametrize("name", ALL_TASKS)
def test_python_loop_equals_rollout_bit_for_bit(name):
    env = miqd.make(name, episode_length=LENGTH)
    teams = random_teams(env, 3, seed=11)
    seeds = np.array([3, 1234567, 2**63 + 5], dtype=np.uint64)
    out = env.rollout(teams, seeds, transitions=True)
    assert out["valid"].all(), out["problem"]
    for j in range(len(teams)):
        fitness, descriptor, steps, terminated, log = play(env, miqd.TeamPolicy(env, teams[j]), int(seeds[j]))
        assert out["fitness"][j] == fitness
        assert np.array_equal(out["descriptors"][j], descriptor)
        assert out["steps"][j] == steps and out["terminated"][j] == terminated
        assert out["problem"][j] == ""
        tr = out["transitions"][j]
        assert tr["steps"] == steps
        assert tr["observation_sizes"] == [env.observation_size(a) for a in env.possible_agents]
        assert tr["action_sizes"] == [env.action_size(a) for a in env.possible_agents]
        for t, s in enumerate(log):
            assert np.array_equal(tr["observations"][t], s["obs"]), (j, t)
            assert np.array_equal(tr["actions"][t], s["actions"]), (j, t)
            assert tr["rewards"][t] == np.float32(s["reward"]), (j, t)
            assert np.array_equal(tr["states"][t], s["state"]), (j, t)
            assert np.array_equal(tr["next_states"][t], s["next_state"]), (j, t)
            assert np.array_equal(tr["next_observations"][t], s["next_obs"]), (j, t)
            assert np.array_equal(tr["features"][t], s["features"]), (j, t)
            assert tr["dones"][t] == (1.0 if s["done"] else 0.0), (j, t)
        # the descriptor is the mean of the recorded features phi(s_1)..phi(s_T)
        mean = (tr["features"].astype(np.float64).sum(axis=0) / steps).astype(np.float32)
        assert np.array_equal(mean, out["descriptors"][j])


def test_rollout_without_transitions_gives_the_same_results():
    env = miqd.make("walker2d-2x3", episode_length=LENGTH)
    teams = random_teams(env, 4, seed=2)
    a = env.rollout(teams, [1, 2, 3, 4], transitions=True)
    b = env.rollout(teams, [1, 2, 3, 4])
    assert "transitions" not in b
    for key in ["fitness", "descriptors", "valid", "steps", "terminated"]:
        assert np.array_equal(a[key], b[key]), key
    assert b["fitness"].dtype == np.float64 and b["fitness"].shape == (4,)
    assert b["descriptors"].dtype == np.float32 and b["descriptors"].shape == (4, 2)
    assert b["valid"].dtype == np.bool_ and b["terminated"].dtype == np.bool_
    assert b["steps"].dtype == np.int64 and b["problem"] == [""] * 4


@pytest.mark.parametrize("name", ["coop-point", "halfcheetah-2x3", "ant-4x2"])
def test_rollout_does_not_depend_on_threads(name):
    env = miqd.make(name, episode_length=LENGTH)
    teams = random_teams(env, 5, seed=4)
    seeds = [10, 11, 12, 13, 14]
    one = env.rollout(teams, seeds, transitions=True, action_noise=0.1, threads=1)
    two = env.rollout(teams, seeds, transitions=True, action_noise=0.1, threads=2)
    for key in ["fitness", "descriptors", "valid", "steps", "terminated"]:
        assert np.array_equal(one[key], two[key]), key
    for a, b in zip(one["transitions"], two["transitions"]):
        for key in ["states", "observations", "actions", "rewards", "next_states", "next_observations", "features"]:
            assert np.array_equal(a[key], b[key]), key
    # the noise comes from each episode's stream: reproducible, and it changes the episode
    again = env.rollout(teams, seeds, action_noise=0.1)
    assert np.array_equal(again["fitness"], one["fitness"])
    quiet = env.rollout(teams, seeds)
    assert not np.array_equal(quiet["fitness"], one["fitness"])
    actions = one["transitions"][0]["actions"]
    assert actions.min() >= -1.0 and actions.max() <= 1.0


def test_rollout_with_other_hidden_widths_equals_the_loop():
    env = miqd.make("halfcheetah-6x1", episode_length=LENGTH)
    teams = random_teams(env, 2, seed=8, hidden=(16,), scale=0.5)
    out = env.rollout(teams, [5, 6], hidden=(16,))
    for j in range(2):
        fitness, descriptor, *_ = play(env, env.policy(teams[j], hidden=(16,)), 5 + j)
        assert out["fitness"][j] == fitness and np.array_equal(out["descriptors"][j], descriptor)


def test_rollout_runs_beside_an_interactive_episode():
    # The rollout releases the GIL and runs on copies of an environment no episode steps:
    # stepping the same Env meanwhile changes neither.
    env = miqd.make("halfcheetah-2x3", episode_length=LENGTH)
    teams = random_teams(env, 16, seed=6)
    seeds = list(range(16))
    alone = env.rollout(teams, seeds)
    policy = env.policy(teams[0])
    alone_loop = play(env, policy, 0)[0]
    results = {}
    worker = threading.Thread(target=lambda: results.update(out=env.rollout(teams, seeds, threads=2)))
    worker.start()
    beside_loop = play(env, policy, 0)[0]
    worker.join()
    assert np.array_equal(results["out"]["fitness"], alone["fitness"])
    assert beside_loop == alone_loop == alone["fitness"][0]


def test_rollout_of_a_non_finite_team_is_invalid_not_an_error():
    env = miqd.make("coop-point", episode_length=LENGTH)
    teams = random_teams(env, 2, seed=1)
    teams[1, :] = np.nan
    out = env.rollout(teams, [0, 1])
    assert out["valid"].tolist() == [True, False]
    assert out["fitness"][1] == -math.inf and out["steps"][1] == 0
    assert "non-finite action for agent 0" in out["problem"][1]


def test_rollout_of_no_team():
    env = miqd.make("coop-point", episode_length=LENGTH)
    out = env.rollout(np.zeros((0, env.team_size()), np.float32), [], threads=2)
    assert out["fitness"].shape == (0,) and out["descriptors"].shape == (0, 2) and out["problem"] == []


# --- seeds ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ALL_TASKS)
def test_same_seed_same_episode_other_seed_other_episode(name):
    env = miqd.make(name, episode_length=LENGTH)
    other = miqd.make(name, episode_length=LENGTH)

    def start(e, seed):
        obs, infos = e.reset(seed=seed)
        return np.concatenate([obs[a] for a in e.possible_agents] + [infos["agent_0"]["state"]])

    a = start(env, 42)
    assert np.array_equal(a, start(other, 42))
    assert np.array_equal(a, start(env, 42))
    assert not np.array_equal(a, start(env, 43))
    # seed=None continues the stream: reproducible, and not the seeded start again
    env.reset(seed=42)
    other.reset(seed=42)
    b = start(env, None)
    assert np.array_equal(b, start(other, None)) and not np.array_equal(a, b)
    team = random_teams(env, 1, seed=0)
    out = env.rollout(np.repeat(team, 2, axis=0), [42, 43])
    assert out["fitness"][0] != out["fitness"][1]
    # a new env's stream is Rng(0)
    assert np.array_equal(start(miqd.make(name, episode_length=LENGTH), None), start(env, 0))


# --- coop-point by hand -----------------------------------------------------------------


def test_coop_point_step_follows_the_documented_dynamics_and_reward():
    env = miqd.make("coop-point", episode_length=LENGTH)
    obs, infos = env.reset(seed=9)
    x = np.array([obs["agent_0"][0], obs["agent_1"][0]], np.float64)
    assert np.all(np.abs(x) <= 0.05)  # start 0 + U(-0.05, 0.05)
    assert obs["agent_0"][1:].tolist() == [0.0, 0.0]  # v = 0, t / T = 0
    assert np.allclose(infos["agent_0"]["features"], (x + BOUND) / (2 * BOUND), atol=1e-7)
    assert infos["agent_0"]["step"] == 0

    # x_j += s u_j; r = sum_j (|x_j - g| - |x_j' - g|) - c sum_j u_j^2, and with every x
    # below the goal the progress is s u_j.
    u = np.array([1.0, 0.5])
    obs, rewards, terminations, truncations, infos = env.step({"agent_0": [1.0], "agent_1": np.float32(0.5)})
    assert rewards == {"agent_0": pytest.approx(0.0625, abs=1e-12), "agent_1": pytest.approx(0.0625, abs=1e-12)}
    assert rewards["agent_0"] == pytest.approx(STEP * u.sum() - COST * (u**2).sum(), abs=1e-12)
    x_new = x + STEP * u
    for i, a in enumerate(env.possible_agents):
        assert obs[a][0] == pytest.approx(x_new[i], abs=1e-7)
        assert obs[a][1] == np.float32(STEP * u[i])  # v, the last displacement
        assert obs[a][2] == np.float32(1 / LENGTH)  # t / T
    assert np.allclose(infos["agent_1"]["features"], (x_new + BOUND) / (2 * BOUND), atol=1e-7)
    assert np.allclose(infos["agent_0"]["state"], [*x_new, *(STEP * u), 1 / LENGTH], atol=1e-7)  # [x, v, t / T]
    assert np.array_equal(env.state(), infos["agent_0"]["state"])
    assert terminations == truncations == {"agent_0": False, "agent_1": False}

    # Actions outside [-1, 1] are clipped: (3, -7) acts as (1, -1).
    obs, rewards, *_ = env.step([np.array([3.0], np.float32), [-7.0]])
    assert rewards["agent_0"] == pytest.approx(STEP * (1 - 1) - COST * 2, abs=1e-12)
    assert obs["agent_0"][1] == np.float32(STEP) and obs["agent_1"][1] == np.float32(-STEP)
    assert obs["agent_0"][0] == pytest.approx(x_new[0] + STEP, abs=1e-7)


def test_coop_point_terminates_outside_the_box():
    env = miqd.make("coop-point", episode_length=LENGTH)
    obs, _ = env.reset(seed=3)
    x0 = float(obs["agent_0"][0])
    # x0 - s k < -bound first at this step (x0 is |x0| <= 0.05, far from a boundary case)
    expected = math.floor((x0 + BOUND) / STEP) + 1
    bounds = [env.observation_bounds(a) for a in env.possible_agents]
    steps = 0
    while env.agents:
        obs, rewards, terminations, truncations, infos = env.step([[-1.0], [0.0]])
        steps += 1
        for (low, high), a in zip(bounds, env.possible_agents):
            assert np.all(low <= obs[a]) and np.all(obs[a] <= high)
        assert terminations["agent_0"] == (obs["agent_0"][0] < -BOUND)
        assert not truncations["agent_0"]
    assert steps == expected and terminations == {"agent_0": True, "agent_1": True}
    assert env.steps == steps
    with pytest.raises(RuntimeError, match=r"episode is over \(terminated at step \d+\); call reset"):
        env.step([[0.0], [0.0]])
    env.reset(seed=3)
    assert env.agents == env.possible_agents


def test_coop_point_truncates_at_the_episode_length():
    env = miqd.make("coop-point", episode_length=5)
    env.reset(seed=0)
    for t in range(1, 6):
        obs, _, terminations, truncations, infos = env.step([0.0, 0.0])
        assert truncations["agent_0"] == truncations["agent_1"] == (t == 5)
        assert not terminations["agent_0"]
        assert obs["agent_0"][2] == np.float32(t / 5) and infos["agent_0"]["step"] == t
    assert env.agents == []
    with pytest.raises(RuntimeError, match="truncated at step 5"):
        env.step([0.0, 0.0])


def test_coop_point_rollout_of_a_constant_team_matches_the_closed_form():
    # A linear team (hidden=()) with zero weights and bias atanh(0.1) acts tanh(b) ~ 0.1
    # on every step: x_j(t) = x_j(0) + s a t stays below the goal, so each step pays
    # s (a_0 + a_1) - c (a_0^2 + a_1^2), and the descriptor is the mean of (x_j(t) + 1) / 2
    # over t = 1..T: (x_j(0) + s a (T + 1) / 2 + 1) / 2.
    env = miqd.make("coop-point", episode_length=LENGTH)
    per_agent = np.zeros(4, np.float32)  # [w (1 x 3), b]
    per_agent[3] = np.arctanh(0.1)
    team = np.concatenate([per_agent, per_agent])
    policy = miqd.TeamPolicy(env, team, hidden=())
    obs, _ = env.reset(seed=21)
    x0 = np.array([obs["agent_0"][0], obs["agent_1"][0]], np.float64)
    a = float(policy.act(obs)["agent_0"][0])
    assert a == pytest.approx(0.1, abs=1e-6)
    out = env.rollout(team[None, :], [21], hidden=(), transitions=True)
    T = LENGTH
    assert out["steps"][0] == T and not out["terminated"][0]
    assert out["fitness"][0] == pytest.approx(T * (STEP * 2 * a - COST * 2 * a * a), rel=1e-9)
    assert np.allclose(out["descriptors"][0], (x0 + STEP * a * (T + 1) / 2 + BOUND) / (2 * BOUND), atol=1e-6)
    assert np.all(out["transitions"][0]["actions"] == np.float32(a))


def test_team_policy_is_the_documented_layout():
    # Each agent: layer by layer, the weight matrix (out x in, column-major) then the bias;
    # relu hidden layers, tanh output; agents one after the other.
    env = miqd.make("halfcheetah-2x3", episode_length=LENGTH)
    hidden = (4, 5)
    team = random_teams(env, 1, seed=3, hidden=hidden, scale=0.7)[0]
    policy = env.policy(team, hidden)
    rng = np.random.default_rng(0)
    obs = {a: rng.standard_normal(env.observation_size(a)).astype(np.float32) for a in env.possible_agents}
    actions = policy.act(obs)
    offset = 0
    for a in env.possible_agents:
        sizes = [env.observation_size(a), *hidden, env.action_size(a)]
        y = obs[a].astype(np.float64)
        for layer, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
            w = team[offset:offset + n_in * n_out].astype(np.float64).reshape(n_in, n_out).T
            offset += n_in * n_out
            b = team[offset:offset + n_out].astype(np.float64)
            offset += n_out
            y = w @ y + b
            y = np.tanh(y) if layer == len(sizes) - 2 else np.maximum(y, 0.0)
        assert actions[a].dtype == np.float32 and actions[a].shape == (env.action_size(a),)
        assert np.allclose(actions[a], y, atol=1e-5), a
    assert offset == len(team)


def test_team_policy_accepts_dicts_lists_and_single_agents():
    env = miqd.make("ant-4x2", episode_length=LENGTH)
    team = random_teams(env, 1, seed=5)[0]
    policy = miqd.TeamPolicy(env, team)
    obs, _ = env.reset(seed=1)
    by_dict = policy.act(obs)
    by_list = policy.act([obs[a] for a in env.possible_agents])
    by_index = policy.act({i: obs[a] for i, a in enumerate(env.possible_agents)})
    for i, a in enumerate(env.possible_agents):
        assert np.array_equal(by_dict[a], by_list[a]) and np.array_equal(by_dict[a], by_index[a])
        assert np.array_equal(by_dict[a], policy.act_agent(a, obs[a]))
        assert np.array_equal(by_dict[a], policy.act_agent(i, obs[a].astype(np.float64)))
    assert policy.agents == env.possible_agents and policy.hidden == (64, 64) and policy.num_agents == 4
    params = policy.parameters
    assert params.dtype == np.float32 and np.array_equal(params, team)
    team[:] = 0.0  # the policy holds its own copy
    assert np.array_equal(policy.act(obs)["agent_0"], by_dict["agent_0"])


def test_step_takes_lists_arrays_and_scalars():
    env = miqd.make("halfcheetah-6x1", episode_length=LENGTH)
    results = []
    for actions in ([0.3] * 6, np.full((6, 1), 0.3), {f"agent_{i}": np.float64(0.3) for i in range(6)},
                    [np.array([0.3], np.float32)] * 6):
        env.reset(seed=4)
        obs, rewards, *_ = env.step(actions)
        results.append((obs["agent_5"], rewards["agent_0"]))
    for obs, r in results[1:]:
        assert np.array_equal(obs, results[0][0]) and r == results[0][1]


def test_actions_outside_the_box_act_as_clipped_ones():
    # MaMuJoCo itself does not clip (its control cost would see the raw action): the clip
    # is env::evaluate's, which step() repeats.
    env = miqd.make("halfcheetah-2x3", episode_length=LENGTH)
    results = []
    for actions in ([[1.0, -1.0, 0.5], [1.0, 1.0, -1.0]], [[3.0, -2.0, 0.5], [40.0, 1.0, -1.5]]):
        env.reset(seed=6)
        obs, rewards, *_ = env.step(actions)
        results.append((np.concatenate(list(obs.values())), rewards["agent_0"]))
    assert np.array_equal(results[0][0], results[1][0]) and results[0][1] == results[1][1]


def test_returned_arrays_are_copies():
    env = miqd.make("coop-point", episode_length=LENGTH)
    obs, infos = env.reset(seed=2)
    before = env.state().copy()
    obs["agent_0"][:] = 99.0
    infos["agent_0"]["state"][:] = 99.0
    assert np.array_equal(env.state(), before)
    assert infos["agent_0"]["state"] is infos["agent_1"]["state"]  # one array per step, shared


def test_spaces_are_gymnasium_boxes(monkeypatch):
    # A stand-in for gymnasium.spaces.Box that records what it is given.
    class Box:
        def __init__(self, low, high, dtype=None):
            self.low, self.high, self.dtype = low, high, dtype

    fake = types.ModuleType("gymnasium")
    fake.spaces = types.SimpleNamespace(Box=Box)
    monkeypatch.setitem(sys.modules, "gymnasium", fake)
    env = miqd.make("coop-point", episode_length=LENGTH)
    space = env.action_space("agent_1")
    assert space.low.tolist() == [-1.0] and space.high.tolist() == [1.0] and space.dtype == np.float32
    space = env.observation_space(0)
    assert np.array_equal(space.low, env.observation_bounds(0)[0])
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # "not installed"
    with pytest.raises(ImportError, match="needs the gymnasium package"):
        env.action_space(0)


# --- errors -----------------------------------------------------------------------------


def test_unknown_task_lists_the_accepted_names():
    with pytest.raises(ValueError, match="unknown task 'cheetah'") as e:
        miqd.make("cheetah")
    for name in ALL_TASKS:
        assert name in str(e.value)


def test_bad_episode_length():
    with pytest.raises(ValueError, match="episode_length must be >= 1, got 0"):
        miqd.make("coop-point", episode_length=0)
    with pytest.raises(TypeError, match="episode_length must be an integer"):
        miqd.make("coop-point", episode_length=2.5)


def test_step_errors_name_the_agent():
    env = miqd.make("halfcheetah-2x3", episode_length=LENGTH)
    with pytest.raises(RuntimeError, match="no episode yet; call reset"):
        env.step([np.zeros(3), np.zeros(3)])
    with pytest.raises(RuntimeError, match="call reset"):
        env.state()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action of agent_1 must have size 3, shape \(3,\), got shape \(2,\)"):
        env.step({"agent_0": np.zeros(3), "agent_1": np.zeros(2)})
    with pytest.raises(ValueError, match=r"action of agent_0, component 2 is nan"):
        env.step([[0.0, 0.0, np.nan], np.zeros(3)])
    with pytest.raises(ValueError, match=r"action of agent_1, component 0 is inf"):
        env.step([np.zeros(3), [np.inf, 0.0, 0.0]])
    with pytest.raises(ValueError, match="no action for agent_1"):
        env.step({"agent_0": np.zeros(3)})
    with pytest.raises(ValueError, match="unknown agent 'agent_7'"):
        env.step({"agent_0": np.zeros(3), "agent_1": np.zeros(3), "agent_7": np.zeros(3)})
    with pytest.raises(ValueError, match="two actions for agent_0"):
        env.step({"agent_0": np.zeros(3), 0: np.zeros(3), "agent_1": np.zeros(3)})
    with pytest.raises(ValueError, match="3 actions for 2 agents"):
        env.step([np.zeros(3)] * 3)
    with pytest.raises(ValueError, match="agent index 2 is out of range"):
        env.action_size(2)
    # a refused step leaves the episode as it was
    assert env.steps == 0 and env.agents == env.possible_agents
    env.step([np.zeros(3), np.zeros(3)])
    assert env.steps == 1


def test_rollout_and_policy_errors_name_the_argument():
    env = miqd.make("coop-point", episode_length=LENGTH)
    P = env.team_size()
    with pytest.raises(ValueError, match=rf"teams .* must have shape \(n, {P}\), got \(2, 5\)"):
        env.rollout(np.zeros((2, 5), np.float32), [0, 1])
    with pytest.raises(ValueError, match=rf"TeamPolicy: params must have shape \({P},\), got \(7,\)"):
        miqd.TeamPolicy(env, np.zeros(7, np.float32))
    teams = np.zeros((2, P), np.float32)
    with pytest.raises(ValueError, match=r"seeds .* must have shape \(2,\)"):
        env.rollout(teams, [0, 1, 2])
    with pytest.raises(ValueError, match="seed 1 is negative"):
        env.rollout(teams, [0, -1])
    with pytest.raises(ValueError, match="expected integers, got dtype float64"):
        env.rollout(teams, [0.5, 1.0])
    with pytest.raises(ValueError, match="threads must be >= 1, got 0"):
        env.rollout(teams, [0, 1], threads=0)
    with pytest.raises(ValueError, match="action_noise must be finite and >= 0"):
        env.rollout(teams, [0, 1], action_noise=-0.1)
    with pytest.raises(ValueError, match="hidden width must be >= 1, got 0"):
        env.team_size((64, 0))
    with pytest.raises(ValueError, match=r"act: observation of agent_1 must have size 3"):
        miqd.TeamPolicy(env, teams[0]).act([np.zeros(3), np.zeros(4)])
    with pytest.raises(ValueError, match=r"seed must be in \[0, 2\*\*64\), got -3"):
        env.reset(seed=-3)
    with pytest.raises(ValueError, match="options are not supported"):
        env.reset(seed=0, options={"x": 1})
