"""rone.evolve: rone's run loop on Gymnasium environments, its episodes in workers."""

import json
import os

import gymnasium
import numpy as np
import pytest

import rone

VARIATION = {"length": (0.25, 0.75), "masspole": (0.05, 0.2)}
CONTROLLER = {"kind": "feed-forward", "hidden": 0}
METHOD = {"nee": 5, "nve": 20, "budget": 800, "test_episodes": 50}


def vary_cartpole(env, conditions):
    """Gives CartPole-v1 the pole's length and mass (and what its physics derives from
    them at construction)."""
    cart = env.unwrapped
    cart.length = conditions["length"]
    cart.masspole = conditions["masspole"]
    cart.total_mass = cart.masspole + cart.masscart
    cart.polemass_length = cart.masspole * cart.length


def raise_on_long_poles(env, conditions):
    if conditions["length"] > 0.5:
        raise ArithmeticError(f"no pole of length {conditions['length']}")
    vary_cartpole(env, conditions)


def multi_binary_cartpole():
    env = gymnasium.make("CartPole-v1")
    env.action_space = gymnasium.spaces.MultiBinary(2)
    return env


def die(env, conditions):
    os._exit(3)


def cartpole(tmp_path, name, **arguments):
    keys = {"controller": CONTROLLER, "method": METHOD, "seed": 1, **arguments}
    return rone.evolve("CartPole-v1", VARIATION, vary_cartpole, out=tmp_path / name, **keys)


def folder_files(folder):
    """The run folder's files, with what differs by the number of workers (the
    recorded workers, the seconds) taken out."""
    files = {path.name: path.read_bytes() for path in folder.iterdir()}
    summary = json.loads(files.pop("summary.json"))
    assert summary["threads"] >= 1 and summary["seconds"] > 0
    del summary["threads"], summary["seconds"]
    config = files.pop("config.toml").decode().splitlines()
    return files, summary, [line for line in config if not line.startswith("threads = ")]


def test_cartpole_balances_on_fresh_conditions_and_workers_do_not_change_the_run(tmp_path):
    one = cartpole(tmp_path, "one", workers=1)
    two = cartpole(tmp_path, "two", workers=2)
    assert (one.summary["threads"], two.summary["threads"]) == (1, 2)
    assert folder_files(one.folder) == folder_files(two.folder)
    assert sorted(p.name for p in one.folder.iterdir()) == [
        "best.json", "config.toml", "generations.csv", "rone.lock", "summary.json"
    ]
    assert (one.folder / "rone.lock").read_text() == "rone-lock/1\n"
    problem = one.config["problem"]
    assert problem["name"] == "external" and problem["environment"] == "CartPole-v1"
    assert [p["name"] for p in problem["parameters"]] == ["length", "masspole"]
    assert one.summary["evaluations"] <= METHOD["budget"]
    assert one.summary["test"]["mean"] >= 450

    # The chosen controller, loaded and run here on conditions the run never saw.
    env = gymnasium.make("CartPole-v1")
    network = rone.load_controller(one.folder / "best.json")
    rng = np.random.default_rng(2026)
    steps = []
    for _ in range(30):
        conditions = {name: rng.uniform(low, high) for name, (low, high) in VARIATION.items()}
        vary_cartpole(env, conditions)
        observation, _ = env.reset(seed=int(rng.integers(2**31)))
        network.reset()
        done, count = False, 0
        while not done:
            action = int(np.argmax(network.step(observation)))
            observation, _, terminated, truncated, _ = env.step(action)
            done, count = terminated or truncated, count + 1
        steps.append(count)
    assert np.mean(steps) >= 450, steps


class BalancedFraction(gymnasium.Wrapper):
    """The double pole scored as rone scores it: the fraction of the episode's steps
    balanced, as one reward at its end (summing 1/1000 a step would round otherwise,
    and fitness that ties in one rounding need not tie in another)."""

    def reset(self, **arguments):
        self.balanced = 0
        return self.env.reset(**arguments)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.balanced += int(reward)
        end = terminated or truncated
        fraction = self.balanced / self.env.unwrapped.max_steps if end else 0.0
        return observation, fraction, terminated, truncated, info


def scored_double_pole():
    return BalancedFraction(gymnasium.make("rone/DoublePole-v0"))


def test_the_double_pole_evolves_as_rone_run_evolves_it(rone_cli, tmp_path):
    """The run loop is rone's: on its own double pole (through Gymnasium, conditions as
    reset options) rone.evolve makes the run `rone run` makes, bit for bit."""
    method = {"nee": 3, "nve": 10, "budget": 500}
    cli = tmp_path / "cli"
    rone_cli(
        "run", "--seed", 4, "--out", cli,
        *(f"--set=method.{key}={value}" for key, value in method.items()),
    )
    env = gymnasium.make("rone/DoublePole-v0").unwrapped
    variation = dict(zip(env.parameters, zip(env.low.tolist(), env.high.tolist())))
    run = rone.evolve(
        scored_double_pole, variation, "reset-options", out=tmp_path / "py", seed=4,
        workers=0, method=method,
    )
    expected = rone.read_run(cli)
    assert len(run.generations["generation"]) > 3
    assert (cli / "generations.csv").read_bytes() == (run.folder / "generations.csv").read_bytes()
    np.testing.assert_array_equal(run.best.parameters, expected.best.parameters)
    for key in ["best_performance", "best_generation", "evaluations", "test"]:
        assert run.summary[key] == expected.summary[key]


def test_neat_runs_through_evolve(tmp_path):
    run = rone.evolve(
        "CartPole-v1", VARIATION, vary_cartpole, out=tmp_path / "neat", workers=0,
        algorithm={"name": "neat", "population": 30},
        method={"nee": 2, "nve": 5, "budget": 200, "test_episodes": 5},
    )
    assert run.best.kind == "neat" and run.summary["generations"] >= 2
    assert run.best.to_dict()["genome"]


@pytest.mark.parametrize("workers", [0, 1])
def test_an_episode_that_raises_stops_the_run_with_its_traceback_and_a_checkpoint(tmp_path, workers):
    out = tmp_path / "raises"
    with pytest.raises(rone.WorkerError) as raised:
        rone.evolve(
            "CartPole-v1", VARIATION, raise_on_long_poles, out=out, workers=workers,
            controller=CONTROLLER, method=METHOD,
        )
    message = str(raised.value)
    assert "ArithmeticError: no pole of length" in message and "raise_on_long_poles" in message
    assert "candidate" in message and "episode seed" in message and "resume=True" in message
    assert (out / "checkpoint.cbor").is_file() and not (out / "summary.json").exists()
    # Mended, the run resumes and ends as a run that never failed.
    resumed = rone.evolve(
        "CartPole-v1", VARIATION, vary_cartpole, out=out, workers=workers,
        controller=CONTROLLER, method=METHOD, resume=True,
    )
    whole = cartpole(tmp_path, "whole", workers=workers)
    assert folder_files(resumed.folder) == folder_files(whole.folder)


def test_a_worker_that_dies_stops_the_run(tmp_path):
    with pytest.raises(rone.WorkerError, match="died.*exit code 3"):
        rone.evolve(
            "CartPole-v1", VARIATION, die, out=tmp_path / "dies", workers=2,
            controller=CONTROLLER, method=METHOD,
        )
    assert (tmp_path / "dies" / "checkpoint.cbor").is_file()


def test_a_callback_stops_the_run_after_a_checkpoint_and_the_run_resumes(tmp_path):
    seen = []

    def callback(row):
        seen.append(row["generation"])
        if row["generation"] == 3:
            raise KeyboardInterrupt

    out = tmp_path / "stopped"
    with pytest.raises(KeyboardInterrupt):
        cartpole(tmp_path, "stopped", workers=0, callback=callback)
    assert seen == [0, 1, 2, 3] and (out / "checkpoint.cbor").is_file()
    assert len(rone.read_run(out).generations["generation"]) == 4
    resumed = cartpole(tmp_path, "stopped", workers=0, resume=True)
    assert folder_files(resumed.folder) == folder_files(cartpole(tmp_path, "whole", workers=0).folder)
    # Finished, the run is returned as it is; another experiment in its folder is refused.
    assert cartpole(tmp_path, "stopped", workers=0, resume=True).summary == resumed.summary
    with pytest.raises(ValueError, match="another experiment"):
        cartpole(tmp_path, "stopped", workers=0, resume=True, method={**METHOD, "nee": 4})


def test_bad_arguments_are_refused_before_any_episode(tmp_path):
    def evolve(**arguments):
        keys = {"variation": VARIATION, "out": tmp_path / "bad", "workers": 0, **arguments}
        return rone.evolve("CartPole-v1", apply=vary_cartpole, **keys)

    with pytest.raises(ValueError, match="method.nees"):
        evolve(method={"nees": 3})
    with pytest.raises(ValueError, match="algorithm.name"):
        evolve(algorithm="pso")
    with pytest.raises(ValueError, match="problem.parameters"):
        evolve(variation={"length": (0.75, 0.25)})
    with pytest.raises(ValueError, match="needs apply"):
        rone.evolve("CartPole-v1", VARIATION, out=tmp_path / "bad")
    with pytest.raises(ValueError, match="workers"):
        evolve(workers=-1)
    with pytest.raises(ValueError, match="choose one"):
        evolve(resume=True, force=True)
    with pytest.raises(ValueError, match="the argument workers="):
        evolve(run={"threads": 2})
    with pytest.raises(TypeError, match="picklable"):
        rone.evolve(
            "CartPole-v1", VARIATION, lambda env, c: None, out=tmp_path / "bad", workers=1
        )
    with pytest.raises(TypeError, match="observation space is Tuple"):
        rone.evolve(lambda: gymnasium.make("Blackjack-v1"), out=tmp_path / "bad", workers=0)
    with pytest.raises(TypeError, match="action space is MultiBinary"):
        rone.evolve(multi_binary_cartpole, out=tmp_path / "bad", workers=0)
    assert not (tmp_path / "bad").exists()
    (tmp_path / "bad").mkdir()
    with pytest.raises(ValueError, match="already exists"):
        evolve()
    # A folder that is not a run's is never replaced.
    (tmp_path / "bad" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="notes.txt"):
        evolve(force=True)
    assert (tmp_path / "bad" / "notes.txt").read_text() == "mine"
