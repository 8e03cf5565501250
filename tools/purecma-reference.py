"""The CMA-ES reference medians of crates/rone/tests/it/references.rs and the guide's table
(docs/algorithms.md, "Checking an algorithm"): purecma (the `cma` package's plain-Python
CMA-ES, Hansen) with the step-size rule of the tutorial that rone implements (Hansen, The
CMA Evolution Strategy: A Tutorial, 2016): the damping d_σ = 1 + 2 max(0, √((μ_eff − 1)/
(n + 1)) − 1) + c_σ and equation (44), σ ← σ exp(c_σ/d_σ (‖p_σ‖/E‖N(0, I)‖ − 1)). purecma's
own rule (d_σ = 2μ_eff/λ + 0.3 + c_σ, and σ ← σ exp(min(1, c_σ/d_σ (‖p_σ‖²/n − 1)/2)))
is another algorithm's: it needs about 9% more evaluations on the sphere.

10 dimensions, 25 seeds (Python's `random` seeded 0…24), x0 = 0.5·1 (0 for Rosenbrock),
σ0 = 0.5, the default λ and weights, until f ≤ 1e-8 (at most 10⁵ evaluations); prints
each function's median evaluations over the solved runs, and how many were solved, as
`rone functions` counts them (whole generations).

Not run by the tests or CI (it needs the `cma` package):

    python3 -m venv /tmp/cma && /tmp/cma/bin/pip install cma==4.6.0
    /tmp/cma/bin/python tools/purecma-reference.py
"""

import math
import random
import statistics

from cma.more_algorithms import purecma

N = 10
CHI_N = math.sqrt(N) * (1 - 1 / (4 * N) + 1 / (21 * N * N))


def sphere(x):
    return sum(v * v for v in x)


def ellipsoid(x):
    return sum(10 ** (6 * i / (N - 1)) * v * v for i, v in enumerate(x))


def rosenbrock(x):
    return sum(100 * (b - a * a) ** 2 + (1 - a) ** 2 for a, b in zip(x, x[1:]))


class TutorialStepSize(purecma.CMAES):
    """purecma, its σ update replaced by the tutorial's (its last step, so the other
    updates of a generation see the same σ)."""

    def tell(self, arx, fitvals):
        par = self.params
        par.damps = 1 + 2 * max(0, math.sqrt((par.mueff - 1) / (N + 1)) - 1) + par.cs
        sigma = self.sigma
        super().tell(arx, fitvals)
        norm = math.sqrt(sum(p * p for p in self.ps))
        self.sigma = sigma * math.exp(par.cs / par.damps * (norm / CHI_N - 1))


for name, f, x0 in [("sphere", sphere, 0.5), ("ellipsoid", ellipsoid, 0.5),
                    ("rosenbrock", rosenbrock, 0.0)]:
    solved = []
    for seed in range(25):
        random.seed(seed)
        es = TutorialStepSize(N * [x0], 0.5, ftarget=1e-8, maxfevals=100_000)
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [f(x) for x in xs])
        if es.best.f <= 1e-8:
            solved.append(es.counteval)
    print(f"{name}: median {statistics.median(solved)} evaluations, {len(solved)}/25 solved")
