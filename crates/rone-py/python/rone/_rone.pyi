"""Type stubs of rone's native module (the classes ``rone`` re-exports)."""

from collections.abc import Callable
from typing import Any

import os

import numpy as np
import numpy.typing as npt

__version__: str

OPTIMIZERS: tuple[str, ...]
"""The optimizer classes' names, in the order of rone's list of algorithms."""

class Optimizer:
    """An ask/tell optimizer over real vectors. Fitness is MAXIMISED."""

    algorithm: str
    """The algorithm's name in the experiment file (``algorithm.name``)."""
    summary: str
    """What the algorithm is, and its reference."""

    def ask(self) -> npt.NDArray[np.float64]:
        """The candidates of the next generation, one per row: shape (λ, dim)."""
    def tell(self, fitness: npt.ArrayLike) -> None:
        """The fitness (maximised; NaN refused, -inf for a failure) of the last ask's rows."""
    @property
    def dim(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def generation(self) -> int:
        """Generations told so far."""
    @property
    def mean(self) -> npt.NDArray[np.float64] | None:
        """The centre of the search distribution (None for SSS)."""
    @property
    def sigma(self) -> float | npt.NDArray[np.float64]:
        """σ (an array for SNES and PGPE; the mean mutation size for SSS)."""
    @property
    def extra_candidate(self) -> npt.NDArray[np.float64] | None:
        """The mean, to evaluate beside the population, with evaluate_centre=True."""
    @property
    def restarts(self) -> list[dict[str, Any]]:
        """CMA-ES's restarts so far (with restarts="ipop" or "bipop")."""
    @property
    def config(self) -> dict[str, Any]:
        """Every key of the algorithm, resolved for this dimension."""
    def state_dict(self) -> dict[str, Any]:
        """The whole state; load_state_dict (or a pickle) continues identically."""
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Replaces the state with one of the same class, dimension and settings."""

class XNES(Optimizer):
    """xNES. Keys: variant, population, eta_mu, eta_sigma, eta_b, sigma0, init_range, ..."""

    def __init__(
        self, dim: int, seed: int = 0, x0: npt.ArrayLike | None = None, **keys: Any
    ) -> None: ...

class SNES(Optimizer):
    """sNES. Keys: variant, population, eta_mu, eta_sigma, sigma0, init_range, ..."""

    def __init__(
        self, dim: int, seed: int = 0, x0: npt.ArrayLike | None = None, **keys: Any
    ) -> None: ...

class CMAES(Optimizer):
    """CMA-ES. Keys: variant, population, parents, sigma0, active, restarts, ..."""

    def __init__(
        self, dim: int, seed: int = 0, x0: npt.ArrayLike | None = None, **keys: Any
    ) -> None: ...

class SSS(Optimizer):
    """The stochastic steady state (μ+μ) strategy. Keys: parents, mutation_rate, ..."""

    def __init__(
        self, dim: int, seed: int = 0, x0: npt.ArrayLike | None = None, **keys: Any
    ) -> None: ...

class OpenAIES(Optimizer):
    """OpenAI-ES. Keys: samples, noise_std, step, weight_decay, evaluate_centre, ..."""

    def __init__(
        self, dim: int, seed: int = 0, x0: npt.ArrayLike | None = None, **keys: Any
    ) -> None: ...

class PGPE(Optimizer):
    """PGPE with ClipUp. Keys: samples, step, max_speed, momentum, sigma0, stdev_learning_rate, ..."""

    def __init__(
        self, dim: int, seed: int = 0, x0: npt.ArrayLike | None = None, **keys: Any
    ) -> None: ...

class Network:
    """A controller that steps: a fixed network of rone's layout, or a loaded NEAT one."""

    def __init__(
        self,
        kind: str,
        inputs: int,
        hidden: int,
        outputs: int,
        parameters: npt.ArrayLike,
        activation: str = "tanh",
        output_activation: str = "tanh",
        bias_input: float | None = None,
        action: str = "identity",
    ) -> None:
        """kind: feed-forward, elman, fully-recurrent or lstm; parameters: biases first,
        then each receiver's incoming weights (the layout of a controller file);
        bias_input: no biases and one more input of this constant value (the paper's
        bias unit); action: identity, or centred (each output a acts as 2(a - 0.5))."""
    @staticmethod
    def parameter_count(
        kind: str, inputs: int, hidden: int, outputs: int, bias_input: float | None = None
    ) -> int: ...
    def reset(self) -> None:
        """Sets every activation to 0, as at the start of an episode."""
    def step(self, observation: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """One step: the observation (inputs numbers) in, the outputs out."""
    @property
    def kind(self) -> str: ...
    @property
    def inputs(self) -> int: ...
    @property
    def outputs(self) -> int: ...
    @property
    def parameters(self) -> npt.NDArray[np.float64] | None:
        """The flat parameters (None for NEAT)."""
    @property
    def record(self) -> dict[str, Any] | None:
        """A loaded file's problem, performance, fitness, generation, evaluations, seed."""
    def to_dict(self) -> dict[str, Any]:
        """The network as a controller file holds it."""
    def to_json(self) -> str:
        """The body of a controller file, as JSON text."""
    @staticmethod
    def from_json(text: str) -> Network:
        """The network of a controller file's body in JSON (what to_json gives)."""

def load_controller(path: str | os.PathLike[str]) -> Network:
    """The controller saved at path (a rone-controller/1 file, such as best.json)."""

def toml_loads(text: str, origin: str) -> dict[str, Any]:
    """TOML text as Python values (for a run's config.toml); origin names it in errors."""

class ProblemEpisode:
    """What every problem's episode shows: its variation space, steps and description."""

    @property
    def parameters(self) -> list[str]: ...
    @property
    def low(self) -> list[float]: ...
    @property
    def high(self) -> list[float]: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def description(self) -> dict[str, Any]: ...

class DoublePoleEpisode(ProblemEpisode):
    """One double-pole episode stepped from Python (behind rone/DoublePole-v0)."""

    def __init__(self, **keys: Any) -> None: ...
    @property
    def observation_size(self) -> int: ...
    def reset(self, conditions: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def step(self, action: float) -> tuple[npt.NDArray[np.float64], float, bool, bool]: ...

class SwarmEpisode(ProblemEpisode):
    """One swarm-foraging episode stepped from Python (behind rone/SwarmForaging-v0)."""

    def __init__(self, **keys: Any) -> None: ...
    @property
    def robots(self) -> int: ...
    @property
    def observation_size(self) -> int: ...
    @property
    def action_size(self) -> int: ...
    def reset(self, conditions: npt.ArrayLike, episode_seed: int) -> npt.NDArray[np.float64]: ...
    def step(self, actions: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], float, bool]: ...

class WorkerError(RuntimeError):
    """An episode of rone.evolve could not be run: its environment raised, or its worker
    process died. The message holds the episode and the Python traceback."""

def run_external(
    sections: dict[str, Any],
    out: str,
    pool: Any,
    workers: int,
    resume: bool,
    force: bool,
    callback: Callable[[dict[str, Any]], None] | None,
) -> None:
    """The native half of rone.evolve: the run loop, its episodes run by pool."""
