"""rone/DoublePole-v0: a run's best controller scores in it what `rone eval` reports."""

import json

import gymnasium
import numpy as np
import pytest

import rone


@pytest.fixture(scope="module")
def best(rone_cli, tmp_path_factory):
    """A run's best controller (a short run of the default experiment)."""
    folder = tmp_path_factory.mktemp("gym") / "run"
    rone_cli("run", "--set", "method.budget=60000", "--seed", 2, "--out", folder)
    return folder / "best.json"


def episode(env, network, conditions):
    """One episode of `network` in `env` from `conditions`: its score and steps."""
    observation, info = env.reset(options={"conditions": conditions})
    network.reset()
    total, steps, done = 0.0, 0, False
    while not done:
        action = network.step(observation)
        observation, reward, terminated, truncated, _ = env.step(action)
        total += reward
        steps += 1
        done = terminated or truncated
    return total / env.unwrapped.max_steps, steps


def test_a_saved_controller_scores_what_rone_eval_reports(rone_cli, best):
    evaluation = json.loads(rone_cli("eval", best, "--episodes", 25, "--seed", 3, "--each"))
    env = gymnasium.make("rone/DoublePole-v0", variant="extended")
    assert env.unwrapped.parameters == evaluation["parameters"]
    network = rone.load_controller(best)
    scores = [episode(env, network, e["conditions"])[0] for e in evaluation["each"]]
    assert scores == [e["score"] for e in evaluation["each"]]  # the same bits
    assert np.mean(scores) == pytest.approx(evaluation["performance"], rel=0, abs=1e-15)
    assert len(set(scores)) > 1  # the conditions matter


def test_conditions_are_drawn_from_the_seed_or_given_by_name():
    env = gymnasium.make("rone/DoublePole-v0")
    first, info = env.reset(seed=5)
    again, info_again = env.reset(seed=5)
    np.testing.assert_array_equal(first, again)
    assert info == info_again and list(info["conditions"]) == env.unwrapped.parameters
    named = dict(info["conditions"])
    by_name, _ = env.reset(options={"conditions": named})
    np.testing.assert_array_equal(by_name, first)
    assert env.observation_space.shape == (3,) and env.action_space.shape == (1,)
    classic = gymnasium.make("rone/DoublePole-v0", variant="classic-markov")
    assert classic.observation_space.shape == (6,)


def test_an_episode_ends_and_bad_conditions_or_keys_are_refused():
    env = gymnasium.make("rone/DoublePole-v0", max_steps=5)
    env.reset(seed=1)
    rewards = [env.step(np.zeros(1))[1:4] for _ in range(5)]
    assert rewards[-1] == (1.0, False, True)  # truncated at max_steps
    with pytest.raises(RuntimeError, match="reset\\(\\) before step\\(\\)"):
        env.step(np.zeros(1))
    pushed = gymnasium.make("rone/DoublePole-v0")
    pushed.reset(seed=1)
    for step in range(1, 1001):
        _, reward, terminated, truncated, _ = pushed.step(np.ones(1))
        if terminated:
            break
    assert terminated and not truncated and reward == 0.0 and step < 1000
    with pytest.raises(ValueError, match="x = 3.0 is outside the variation space"):
        env.reset(options={"conditions": [3.0, 0, 0, 0, 0, 0]})
    with pytest.raises(ValueError, match="expected 6 values"):
        env.reset(options={"conditions": [0.0, 0.0]})
    with pytest.raises(ValueError, match="unknown \\['y'\\]"):
        env.reset(options={"conditions": {"y": 0.0}})
    with pytest.raises(ValueError, match="unknown field `pole_mass`"):
        gymnasium.make("rone/DoublePole-v0", pole_mass=0.2)
    with pytest.raises(ValueError, match="max_steps = 0 is not allowed"):
        gymnasium.make("rone/DoublePole-v0", max_steps=0)


@pytest.fixture(scope="module")
def swarm_best(rone_cli, tmp_path_factory):
    """A swarm run's best controller (two generations of short episodes)."""
    folder = tmp_path_factory.mktemp("swarm")
    experiment = folder / "swarm.toml"
    experiment.write_text(
        '[problem]\nname = "swarm-foraging"\nsteps = 150\n'
        "[method]\nnee = 1\nnve = 2\nbudget = 60\ntest_episodes = 1\n"
    )
    rone_cli("run", experiment, "--out", folder / "run", "--seed", 1)
    return folder / "run" / "best.json"


def test_a_swarm_controller_scores_in_gymnasium_what_rone_eval_reports(rone_cli, swarm_best):
    evaluation = json.loads(rone_cli("eval", swarm_best, "--episodes", 4, "--seed", 5, "--each"))
    env = gymnasium.make("rone/SwarmForaging-v0", steps=150)
    robots = env.unwrapped.robots
    assert env.observation_space.shape == (robots, 15) and env.action_space.shape == (robots, 4)
    assert env.unwrapped.parameters == evaluation["parameters"]
    # One copy of the controller per robot, each with its own state, as in rone.
    networks = [rone.load_controller(swarm_best) for _ in range(robots)]
    scores = []
    for e in evaluation["each"]:
        options = {"conditions": e["conditions"], "episode_seed": e["episode_seed"]}
        observation, info = env.reset(options=options)
        assert info["episode_seed"] == e["episode_seed"]
        for network in networks:
            network.reset()
        total, steps, done = 0.0, 0, False
        while not done:
            actions = np.stack([n.step(row) for n, row in zip(networks, observation)])
            observation, reward, terminated, truncated, _ = env.step(actions)
            total += reward
            steps += 1
            done = terminated or truncated
        assert steps == 150 and not terminated
        scores.append(total)
    assert scores == [e["score"] for e in evaluation["each"]]  # the same bits
    with pytest.raises(RuntimeError, match="reset"):
        env.step(actions)
    with pytest.raises(ValueError, match="actions has"):
        env.reset(seed=1)
        env.step(np.zeros((robots, 3)))
    with pytest.raises(ValueError, match="problem.robots"):
        gymnasium.make("rone/SwarmForaging-v0", robots=0)


def test_the_swarm_draws_its_conditions_and_episode_seed_from_the_reset_seed():
    env = gymnasium.make("rone/SwarmForaging-v0")
    first, info = env.reset(seed=3)
    again, info_again = env.reset(seed=3)
    np.testing.assert_array_equal(first, again)
    assert info == info_again and info["episode_seed"] == 3
    assert list(info["conditions"]) == env.unwrapped.parameters[: len(info["conditions"])]
    other, _ = env.reset(seed=4)
    assert not np.array_equal(first, other)
