"""Writes crates/rone/tests/data/pgpe_evotorch.json: EvoTorch's PGPE (with ClipUp, its
default) on the sphere, generation by generation, for the test that rone's PGPE makes
the same updates from the same samples (`the_updates_are_evotorchs` in
crates/rone/src/optim/pgpe.rs).

Not run by the tests or CI (it needs PyTorch and EvoTorch):

    python3 -m venv /tmp/evo && /tmp/evo/bin/pip install torch==2.5.1 evotorch==0.6.1
    /tmp/evo/bin/python tools/pgpe-reference.py crates/rone/tests/data/pgpe_evotorch.json

For each set-up it records the start, and for each generation the population EvoTorch
sampled, its fitness (rone's: −f, maximised), and the centre and standard deviations
after EvoTorch learned from it.
"""

import json
import sys

import evotorch
import torch
from evotorch import Problem
from evotorch.algorithms import PGPE

DIM, DIRECTIONS, GENERATIONS = 5, 5, 40

SETUPS = [
    # rone's keys, and EvoTorch's arguments for the same
    (
        {"step": 0.05, "sigma0": 0.5},
        {"center_learning_rate": 0.05, "stdev_learning_rate": 0.1},
    ),
    (
        {
            "step": 0.1,
            "max_speed": 0.3,
            "momentum": 0.5,
            "sigma0": 0.5,
            "stdev_learning_rate": 0.5,
            "stdev_max_change": 0.1,
        },
        {
            "center_learning_rate": 0.1,
            "stdev_learning_rate": 0.5,
            "stdev_max_change": 0.1,
            "optimizer_config": {"max_speed": 0.3, "momentum": 0.5},
        },
    ),
]


def sphere(x):
    return torch.sum(x * x, dim=-1)


def record(keys, arguments, seed):
    torch.manual_seed(seed)
    problem = Problem(
        "min", sphere, solution_length=DIM, initial_bounds=(-1, 1), dtype=torch.float64,
        vectorized=True, seed=seed,
    )
    searcher = PGPE(
        problem,
        popsize=2 * DIRECTIONS,
        center_init=torch.full((DIM,), 2.0, dtype=torch.float64),
        stdev_init=keys["sigma0"],
        **arguments,
    )
    generations = []
    searcher.step()  # the first step samples and evaluates only
    for _ in range(GENERATIONS):
        population = searcher.population.values.clone()
        fitness = -searcher.population.evals[:, 0].clone()
        searcher.step()  # learns from that population, then samples the next
        generations.append(
            {
                "population": population.tolist(),
                "fitness": fitness.tolist(),
                "centre": searcher._get_mu().tolist(),
                "sigma": searcher._get_sigma().tolist(),
            }
        )
    return {
        "keys": {"samples": DIRECTIONS, **keys},
        "centre": [2.0] * DIM,
        "generations": generations,
    }


source = f"EvoTorch {evotorch.__version__}, PyTorch {torch.__version__}: tools/pgpe-reference.py"
setups = [record(keys, arguments, seed) for seed, (keys, arguments) in enumerate(SETUPS)]
with open(sys.argv[1], "w") as out:
    json.dump({"source": source, "setups": setups}, out, indent=1)
