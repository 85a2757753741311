#!/usr/bin/python3
"""MAP-Elites (or any algorithm of miqd.algorithms()) with the episodes run by a simulator
written in Python: here env::CoopPoint, rewritten in numpy from its documented dynamics.

Algorithm.ask() hands out the batch's teams and the episode streams; the script runs every
episode itself and Algorithm.tell() takes the returns and descriptors (and, for the
algorithms with a critic, the transitions) back. Because the task below computes exactly
the C++ task's numbers, drawing from the same streams, the run is bit for bit the one
``step()`` gives; the script checks it as it goes.

    examples/python/own_simulator.py --algo pga-me --iterations 20
"""
import argparse

import numpy as np

import miqd


class NumpyCoopPoint:
    """env::CoopPoint with its default parameters (2 agents, one coordinate each) in numpy.

    The state is float64; what the agents see (observations, state, features) is rounded to
    float32, as the C++ task rounds it. Agent a pushes coordinate a of a point towards the
    goal 0.5; the team's reward is the progress in L1 distance minus a quadratic action cost.
    """

    agents = 2
    step_size, action_cost, goal, start, reset_noise, bound = 0.05, 0.01, 0.5, 0.0, 0.05, 1.0

    def __init__(self, episode_length):
        self.length = episode_length

    def reset(self, rng):
        """x_j = start + U(-noise, noise) in coordinate order, from the episode's stream."""
        self.x = np.array([self.start + rng.uniform(-self.reset_noise, self.reset_noise) for _ in range(self.agents)])
        self.v = np.zeros(self.agents)
        self.t = 0

    def state(self):
        return np.concatenate([self.x, self.v, [self.t / self.length]]).astype(np.float32)

    def observations(self):
        """Agent a sees [x_a, v_a, t / T]."""
        s = self.state()
        return [np.array([s[a], s[self.agents + a], s[-1]], dtype=np.float32) for a in range(self.agents)]

    def features(self):
        """phi_j = (x_j + bound) / (2 bound), clipped to [0, 1]; the descriptor is its mean."""
        return np.clip((self.x + self.bound) / (2.0 * self.bound), 0.0, 1.0).astype(np.float32)

    def step(self, u):
        reward, outside = 0.0, False
        for j in range(self.agents):
            a = min(max(float(u[j]), -1.0), 1.0)
            before = abs(self.x[j] - self.goal)
            self.v[j] = self.step_size * a
            self.x[j] += self.v[j]
            reward += before - abs(self.x[j] - self.goal) - self.action_cost * a * a
            outside = outside or abs(self.x[j]) > self.bound
        self.t += 1
        return reward, outside


TRANSITION_KEYS = ("states", "observations", "actions", "rewards", "next_states", "next_observations", "dones",
                   "features")


def episode(env, policy, rng, length, action_noise, record):
    """One episode as the library's rollout runs it: the reset draws from `rng` first, then
    every step draws one normal per action component (in agent order) for the action noise."""
    env.reset(rng)
    ret, feature_sum, steps = 0.0, np.zeros(env.agents), 0
    transitions = {k: [] for k in TRANSITION_KEYS}
    for _ in range(length):
        obs = env.observations()
        actions = policy.act(obs)
        joint = np.concatenate([actions[f"agent_{a}"] for a in range(env.agents)]).astype(np.float64)
        if action_noise > 0:
            joint = np.array([v + action_noise * rng.normal() for v in joint])
        joint = np.clip(joint, -1.0, 1.0).astype(np.float32)
        state = env.state()
        reward, terminated = env.step(joint)
        ret += reward
        phi = env.features()
        feature_sum += phi.astype(np.float64)
        steps += 1
        if record:
            for key, value in zip(TRANSITION_KEYS, (state, np.concatenate(obs), joint, reward, env.state(),
                                                    np.concatenate(env.observations()), float(terminated), phi)):
                transitions[key].append(value)
        if terminated:
            break
    descriptor = (feature_sum / steps).astype(np.float32)
    return ret, descriptor, {k: np.array(v, dtype=np.float32) for k, v in transitions.items()}


def evaluate(request, hidden):
    """The results dict tell() takes, every episode of the request run in numpy."""
    sizes = miqd.make("coop-point")  # TeamPolicy's sizes; the episodes are NumpyCoopPoint's
    env = NumpyCoopPoint(request["episode_length"])
    fitness, descriptors, transitions = [], [], []
    for j, team in enumerate(request["teams"]):
        f, d, t = episode(env, miqd.TeamPolicy(sizes, team, hidden), request["streams"].split(j),
                          request["episode_length"], request["action_noise"], request["transitions"])
        fitness.append(f)
        descriptors.append(d)
        transitions.append(t)
    results = {"fitness": np.array(fitness), "descriptors": np.array(descriptors)}
    if request["transitions"]:
        results["transitions"] = transitions
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", default="map-elites", choices=[a["name"] for a in miqd.algorithms()])
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--episode-length", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--params", default="{}", help="the config's params object, as JSON")
    args = parser.parse_args()
    import json
    settings = dict(task="coop-point", seed=args.seed, batch=args.batch, init_teams=args.batch,
                    episode_length=args.episode_length, params=json.loads(args.params))
    ours = miqd.Algorithm(args.algo, **settings)      # episodes run here, in numpy
    theirs = miqd.Algorithm(args.algo, **settings)    # the same run, episodes in C++
    hidden = ours.layout["hidden"]
    for i in range(args.iterations + 1):
        row = ours.tell(evaluate(ours.ask(), hidden))
        reference = theirs.step() if i else theirs.initialise()
        same = all(row[c] == reference[c] or (np.isnan(row[c]) and np.isnan(reference[c]))  # NaN: no critic
                   for c in row if not c.startswith("time_") and c != "seconds")
        print(f"iteration {row['iteration']:3d}: qd_score {row['qd_score']:9.4f}  coverage {row['coverage']:.3f}  "
              f"max_fitness {row['max_fitness']:.5f}  {'= step()' if same else 'DIFFERS from step()'}")
        if not same:
            raise SystemExit("the numpy task's run left the C++ run")
    print(f"the numpy task's archive is the C++ task's: "
          f"{np.array_equal(ours.archive['solutions'], theirs.archive['solutions'])}")


if __name__ == "__main__":
    main()
