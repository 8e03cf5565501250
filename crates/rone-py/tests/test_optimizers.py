"""The ask/tell optimizers against `rone functions`, their saved states, and bad input."""

import copy
import json
import pickle

import numpy as np
import pytest

import rone

CLASSES = {getattr(rone, name).algorithm: getattr(rone, name) for name in rone.OPTIMIZERS}


def sphere(x):
    """Σ x_i², summed in order as rone sums it (numpy's pairwise sum rounds otherwise)."""
    total = 0.0
    for v in x:
        total += v * v
    return total


def rosenbrock(x):
    """Σ 100 (x_{i+1} − x_i²)² + (1 − x_i)², in rone's order."""
    total = 0.0
    for a, b in zip(x[:-1], x[1:]):
        u = b - a * a
        w = 1.0 - a
        total += 100.0 * (u * u) + w * w
    return total


FUNCTIONS = {"sphere": sphere, "rosenbrock": rosenbrock}


def minimise(es, function, target, max_evaluations):
    """`rone functions`' loop from Python: ask, evaluate (the extra candidate too), tell
    −f, until the best value reaches the target or the evaluations are spent."""
    evaluations, best = 0, float("inf")
    while evaluations < max_evaluations:
        candidates = es.ask()
        told = len(candidates)
        extra = es.extra_candidate
        if extra is not None:
            candidates = np.vstack([candidates, extra])
        values = [function(list(row)) for row in candidates]
        evaluations += len(values)
        best = min([best, *values])
        es.tell(-np.array(values[:told]))
        if best <= target:
            return evaluations, evaluations, best
    return None, evaluations, best


CASES = [
    # (algorithm, function, dim, x0, keys, max evaluations)
    ("xnes", "sphere", 5, 2.0, {}, 20_000),
    ("xnes", "rosenbrock", 4, None, {}, 20_000),
    ("snes", "sphere", 6, 2.0, {}, 20_000),
    ("snes", "rosenbrock", 4, None, {"variant": "lab"}, 10_000),
    ("cmaes", "sphere", 8, 3.0, {"sigma0": 2.0}, 20_000),
    ("cmaes", "rosenbrock", 5, None, {}, 20_000),
    ("cmaes", "sphere", 6, 3.0, {"restarts": "ipop", "evaluate_centre": True}, 20_000),
    ("sss", "sphere", 5, 1.0, {}, 6_000),
    ("sss", "rosenbrock", 4, None, {"perturbation": "gaussian"}, 6_000),
    ("openai-es", "sphere", 5, 1.0, {"evaluate_centre": True}, 6_000),
    ("openai-es", "rosenbrock", 4, None, {}, 6_000),
    ("pgpe", "sphere", 5, 1.0, {"evaluate_centre": True}, 6_000),
    ("pgpe", "rosenbrock", 4, None, {}, 6_000),
]


def test_the_classes_stubs_and_exports_follow_the_list_of_algorithms():
    """Every algorithm of rone's list (and no other) has its class, exported, stubbed,
    with the name and summary of the list; the cases above cover each."""
    import ast
    import pathlib

    stubs = ast.parse((pathlib.Path(rone.__file__).parent / "_rone.pyi").read_text())
    stubbed = {
        node.name
        for node in stubs.body
        if isinstance(node, ast.ClassDef)
        and any(getattr(base, "id", None) == "Optimizer" for base in node.bases)
    }
    assert stubbed == set(rone.OPTIMIZERS)
    assert set(rone.OPTIMIZERS) <= set(rone.__all__)
    for name in rone.OPTIMIZERS:
        cls = getattr(rone, name)
        assert issubclass(cls, rone.Optimizer) and cls.__name__ == name
        assert cls.algorithm and cls.summary
    assert {case[0] for case in CASES} == set(CLASSES)


@pytest.mark.parametrize("algorithm,function,dim,x0,keys,max_evaluations", CASES)
def test_each_optimizer_gives_the_rone_functions_result(
    rone_cli, algorithm, function, dim, x0, keys, max_evaluations
):
    seed = 7
    arguments = ["functions", "--algorithm", algorithm, "--function", function]
    arguments += ["--dim", dim, "--runs", 1, "--seed", seed, "--max-evals", max_evaluations]
    if x0 is not None:
        arguments += ["--x0", x0]
    for key, value in keys.items():
        arguments += ["--set", f"{key}={str(value).lower() if isinstance(value, bool) else value}"]
    expected = json.loads(rone_cli(*arguments))
    start = None if x0 is None else np.full(dim, x0)
    es = CLASSES[algorithm](dim=dim, seed=seed, x0=start, **keys)
    assert es.config == expected["algorithm"]
    to_target, evaluations, best = minimise(
        es, FUNCTIONS[function], expected["target"], max_evaluations
    )
    run = expected["runs"][0]
    assert to_target == run.get("evaluations_to_target")
    assert evaluations == run["evaluations"]
    assert best == run["final_value"]  # the same bits
    assert es.restarts == run.get("restarts", [])


@pytest.mark.parametrize("algorithm", CLASSES)
@pytest.mark.parametrize("save", ["state_dict", "pickle", "deepcopy"])
@pytest.mark.parametrize("asked", [False, True])
def test_a_saved_state_continues_identically(algorithm, save, asked):
    keys = {"restarts": "bipop", "tol_stagnation": 5} if algorithm == "cmaes" else {}
    es = CLASSES[algorithm](dim=6, seed=3, **keys)
    for _ in range(12):
        es.tell(-np.array([sphere(x) for x in es.ask()]))
    pending = es.ask() if asked else None
    if save == "state_dict":
        twin = CLASSES[algorithm](dim=6, seed=99, **keys)
        twin.load_state_dict(es.state_dict())
    elif save == "pickle":
        twin = pickle.loads(pickle.dumps(es))
    else:
        twin = copy.deepcopy(es)
    assert type(twin) is type(es)
    assert twin.seed == 3 and twin.generation == es.generation
    for _ in range(15):
        if pending is None:
            a, b = es.ask(), twin.ask()
            np.testing.assert_array_equal(a, b)
        else:
            a, pending = pending, None
        fitness = -np.array([sphere(x) for x in a])
        es.tell(fitness)
        twin.tell(fitness)
    if es.mean is not None:
        np.testing.assert_array_equal(es.mean, twin.mean)
    np.testing.assert_array_equal(es.sigma, twin.sigma)
    assert es.state_dict() == twin.state_dict()


def test_a_state_of_another_dimension_algorithm_or_population_is_refused():
    state = rone.CMAES(dim=5, seed=1).state_dict()
    with pytest.raises(ValueError, match="cmaes in 5 dimensions does not fit rone.CMAES in 6"):
        rone.CMAES(dim=6).load_state_dict(state)
    with pytest.raises(ValueError, match="does not fit rone.XNES"):
        rone.XNES(dim=5).load_state_dict(state)
    with pytest.raises(ValueError, match="does not fit"):
        rone.CMAES(dim=5, population=20).load_state_dict(state)
    with pytest.raises(ValueError, match="format"):
        rone.CMAES(dim=5).load_state_dict({**state, "format": "something-else/1"})
    with pytest.raises(ValueError, match="search does not decode"):
        rone.CMAES(dim=5).load_state_dict({**state, "search": b"\x00garbage"})
    with pytest.raises(ValueError, match='no "generation"'):
        rone.CMAES(dim=5).load_state_dict({k: v for k, v in state.items() if k != "generation"})


def test_ask_gives_rows_of_the_dimension_and_the_properties_read_back():
    es = rone.CMAES(dim=7, seed=2, x0=np.arange(7.0), sigma0=0.3, population=12)
    np.testing.assert_array_equal(es.mean, np.arange(7.0))
    assert es.sigma == 0.3 and es.dim == 7 and es.generation == 0
    x = es.ask()
    assert x.shape == (12, 7) and x.dtype == np.float64
    es.tell(np.arange(12))  # integers are numbers too
    assert es.generation == 1
    assert isinstance(es, rone.Optimizer)
    assert rone.SNES(dim=3, sigma0=0.5).sigma.tolist() == [0.5, 0.5, 0.5]
    assert rone.SSS(dim=3).mean is None
    assert rone.CMAES(dim=3).extra_candidate is None
    np.testing.assert_array_equal(
        rone.CMAES(dim=3, x0=[1, 2, 3], evaluate_centre=True).extra_candidate, [1, 2, 3]
    )
    assert "rone.CMAES(dim=7, seed=2, generation=1" in repr(es)


@pytest.mark.parametrize(
    "keys,error,message",
    [
        ({"popsize": 10}, ValueError, "unknown key `popsize` of cmaes, expected one of `variant`"),
        ({"sigma0": -1.0}, ValueError, "sigma0 = -1 is not allowed"),
        ({"variant": "other"}, ValueError, "variant"),
        ({"population": 2**70}, ValueError, "population"),
        ({"sigma0": [1.0]}, ValueError, "algorithm.sigma0"),
        ({"sigma0": object()}, TypeError, "sigma0 must be a bool, an int, a float, a str, a list"),
        ({"name": "xnes"}, ValueError, "name is not a key here"),
    ],
)
def test_bad_keys_are_a_clear_error_naming_the_key(keys, error, message):
    with pytest.raises(error, match=message):
        rone.CMAES(dim=4, **keys)


def test_bad_arrays_and_calls_are_clear_errors():
    with pytest.raises(ValueError, match="dim = 0"):
        rone.XNES(dim=0)
    with pytest.raises(OverflowError):
        rone.XNES(dim=-1)
    with pytest.raises(ValueError, match="x0 has 2 entries, expected 3"):
        rone.XNES(dim=3, x0=[1.0, 2.0])
    with pytest.raises(ValueError, match="x0 must be one-dimensional"):
        rone.XNES(dim=3, x0=np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"x0\[1\] = NaN is not allowed"):
        rone.XNES(dim=3, x0=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="at most"):
        rone.CMAES(dim=10**9)
    es = rone.XNES(dim=3, seed=1)
    with pytest.raises(RuntimeError, match="tell\\(\\) without ask\\(\\)"):
        es.tell(np.zeros(8))
    x = es.ask()
    with pytest.raises(RuntimeError, match="ask\\(\\) again before tell\\(\\)"):
        es.ask()
    with pytest.raises(ValueError, match=f"fitness has 3 entries, expected {len(x)}"):
        es.tell([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="one-dimensional"):
        es.tell(np.zeros((len(x), 1)))
    with pytest.raises(TypeError, match="array of numbers"):
        es.tell(["a"] * len(x))
    with pytest.raises(ValueError, match=r"fitness\[2\] is NaN"):
        es.tell(np.array([0.0, 1.0, np.nan] + [0.0] * (len(x) - 3)))
    es.tell(np.r_[-np.inf, np.zeros(len(x) - 1)])  # -inf is a failure's fitness
    assert es.generation == 1
