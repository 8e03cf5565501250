"""ask + tell from Python: rone's CMA-ES and xNES against pycma's CMA-ES (if installed),
at the same dimension and population; the fitness (the sphere, in numpy) is computed
outside the timed calls. Prints the median time of one generation over repeats.

    python crates/rone-py/benchmarks/ask_tell.py            # d = 165 and 1000
"""

import statistics
import sys
import time

import numpy as np

import rone

try:
    import cma
except ImportError:
    cma = None


def per_generation(ask, tell, generations, repeats):
    """The median, over `repeats`, of the mean time of ask + tell over `generations`."""
    times = []
    for _ in range(repeats):
        spent = 0.0
        for _ in range(generations):
            start = time.perf_counter()
            x = ask()
            spent += time.perf_counter() - start
            f = (np.asarray(x) ** 2).sum(axis=1)
            start = time.perf_counter()
            tell(x, f)
            spent += time.perf_counter() - start
        times.append(spent / generations)
    return statistics.median(times)


def main():
    dims = [int(a) for a in sys.argv[1:]] or [165, 1000]
    print(f"{'d':>5} {'λ':>4} {'what':<32} {'ms / generation':>16}")
    for d in dims:
        generations = 200 if d <= 200 else 30
        es = rone.CMAES(dim=d, seed=1, sigma0=0.5)
        lam = es.config["population"]
        # pycma refreshes its eigendecomposition lazily, every 0.5/(n (c_1 + c_μ))
        # generations (10 at n = 165, 43 at n = 1000); rone's default is the tutorial's.
        c = es.config
        lazy = int(0.5 / (d * (c["c_1"] + c["c_mu"]))) + 1
        cases = {
            "rone.CMAES": es,
            f"rone.CMAES, interval {lazy}": rone.CMAES(
                dim=d, seed=1, sigma0=0.5, eigen_interval=lazy
            ),
            "rone.XNES": rone.XNES(dim=d, seed=1, population=lam),
        }
        results = {}
        for name, optimizer in cases.items():
            optimizer.tell(-(optimizer.ask() ** 2).sum(axis=1))  # warm
            results[name] = per_generation(
                optimizer.ask, lambda x, f, o=optimizer: o.tell(-f), generations, 7
            )
        if cma is not None:
            pycma = cma.CMAEvolutionStrategy(
                np.zeros(d), 0.5, {"popsize": lam, "verbose": -9, "seed": 1}
            )
            pycma.tell(pycma.ask(), [0.0] * lam)
            results[f"pycma {cma.__version__}"] = per_generation(
                pycma.ask, lambda x, f: pycma.tell(x, list(f)), generations, 7
            )
        for name, seconds in results.items():
            print(f"{d:>5} {lam:>4} {name:<32} {1000 * seconds:>16.3f}")
        if cma is not None:
            for name in [n for n in results if n.startswith("rone.CMAES")]:
                ratio = results[f"pycma {cma.__version__}"] / results[name]
                print(f"{d:>5} {lam:>4} {'pycma / ' + name:<32} {ratio:>15.1f}×")


if __name__ == "__main__":
    main()
