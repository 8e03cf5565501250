"""rone.evolve on Gymnasium's CartPole-v1 (pole length and mass varied): environment
steps per second with 0 (this process), 1 and 2 worker processes, against a plain
Python loop over the same environment (a numpy perceptron of the same shape choosing
the actions), and the share of the time spent outside the environment (in the
network, the loop, the pipes and rone's run loop). Medians over repeats.

    python crates/rone-py/benchmarks/evolve.py [budget] [repeats]

CartPole's reward is 1 a step, so a run's steps are the sum of its episodes' returns,
read back from its files: each generation's mean fitness × λ × NEE plus its best's
performance × NVE, and the test's mean × its episodes.
"""

import statistics
import sys
import tempfile
import time

import gymnasium
import numpy as np

import rone

VARIATION = {"length": (0.25, 0.75), "masspole": (0.05, 0.2)}
METHOD = {"nee": 5, "nve": 20, "test_episodes": 50}
CONTROLLER = {"kind": "feed-forward", "hidden": 0}
#: Seconds spent inside the environment's reset and step, in this process.
INSIDE = [0.0]


def vary_cartpole(env, conditions):
    cart = env.unwrapped
    cart.length = conditions["length"]
    cart.masspole = conditions["masspole"]
    cart.total_mass = cart.masspole + cart.masscart
    cart.polemass_length = cart.masspole * cart.length


class Timed(gymnasium.Wrapper):
    """Adds the time spent in reset and step to INSIDE."""

    def reset(self, **arguments):
        start = time.perf_counter()
        result = self.env.reset(**arguments)
        INSIDE[0] += time.perf_counter() - start
        return result

    def step(self, action):
        start = time.perf_counter()
        result = self.env.step(action)
        INSIDE[0] += time.perf_counter() - start
        return result


def timed_cartpole():
    return Timed(gymnasium.make("CartPole-v1"))


def steps_of(run):
    """The environment steps of a finished CartPole run (see the module's doc)."""
    g = run.generations
    lam = run.config["algorithm"]["population"]
    evaluation = float((g["mean_fitness"] * lam * METHOD["nee"]).sum())
    post = float((g["performance"] * METHOD["nve"]).sum())
    return evaluation + post + run.summary["test"]["mean"] * METHOD["test_episodes"]


def evolve(workers, budget, out, env="CartPole-v1"):
    start = time.perf_counter()
    run = rone.evolve(
        env, VARIATION, vary_cartpole, out=out, seed=1, workers=workers, force=True,
        controller=CONTROLLER, method={**METHOD, "budget": budget},
    )
    return run, time.perf_counter() - start


def plain_loop(steps_wanted, seed=1):
    """A plain Python loop: CartPole episodes on random conditions with a random numpy
    perceptron (4 inputs and a bias, 2 tanh outputs, the larger chosen) until
    `steps_wanted` steps; its seconds and the seconds inside the environment."""
    env = timed_cartpole()
    rng = np.random.default_rng(seed)
    weights = rng.normal(size=(2, 4)) * 5
    bias = rng.normal(size=2)
    INSIDE[0] = 0.0
    steps = 0
    start = time.perf_counter()
    while steps < steps_wanted:
        vary_cartpole(env, {k: rng.uniform(*bounds) for k, bounds in VARIATION.items()})
        observation, _ = env.reset(seed=int(rng.integers(2**31)))
        done = False
        while not done:
            action = int(np.argmax(np.tanh(weights @ observation + bias)))
            observation, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
            steps += 1
    return time.perf_counter() - start, INSIDE[0], steps


def main():
    budget = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    rows = {}
    with tempfile.TemporaryDirectory() as folder:
        for workers in (0, 1, 2):
            times, shares = [], []
            for repeat in range(repeats):
                INSIDE[0] = 0.0
                env = timed_cartpole if workers == 0 else "CartPole-v1"
                run, seconds = evolve(workers, budget, f"{folder}/w{workers}", env)
                times.append(seconds)
                if workers == 0:
                    shares.append(1 - INSIDE[0] / seconds)
            steps = steps_of(run)
            episodes = run.summary["evaluations"] + METHOD["test_episodes"]
            rows[f"rone.evolve, workers={workers}"] = (
                steps, episodes, statistics.median(times), statistics.median(shares) if shares else None
            )
        loops = [plain_loop(int(steps)) for _ in range(repeats)]
        seconds = statistics.median(s for s, _, _ in loops)
        share = statistics.median(1 - inside / s for s, inside, _ in loops)
        rows["plain Python loop (numpy perceptron)"] = (loops[0][2], None, seconds, share)
    print(f"budget {budget}, medians of {repeats}")
    print(f"{'what':<40} {'steps':>8} {'episodes':>9} {'s':>7} {'steps/s':>9} {'episodes/s':>11} {'outside env':>12}")
    for name, (steps, episodes, seconds, share) in rows.items():
        per_episode = f"{episodes / seconds:11.0f}" if episodes else f"{'':>11}"
        outside = f"{share:12.1%}" if share is not None else f"{'':>12}"
        print(f"{name:<40} {steps:8.0f} {episodes or '':>9} {seconds:7.2f} {steps / seconds:9.0f} {per_episode} {outside}")


if __name__ == "__main__":
    main()
