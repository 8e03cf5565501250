"""rone's problems as Gymnasium environments: ``rone/DoublePole-v0`` and
``rone/SwarmForaging-v0``.

``gymnasium.make("rone/DoublePole-v0", variant="extended")`` takes the keys of an
experiment file's ``[problem]`` section for its problem. Each episode starts from an
environmental condition (a point of the problem's variation space): given as
``reset(options={"conditions": ...})`` (a sequence in the order of
``env.unwrapped.parameters``, or a dict by name), or else drawn uniformly from the space
with the environment's seeded generator.

The double pole's rewards sum to the steps it balanced, so ``sum / max_steps`` is the
score rone's runs and ``rone eval`` give it. The swarm's observation is every robot's
inputs, a row each, and its action every robot's outputs, a row each (in rone one
controller drives every robot); its rewards are the items released in the nest, whose
sum is the episode's score in rone. Its start also takes an episode seed (which places
robots whose drawn place is taken): ``options={"episode_seed": ...}``, else the seed
given to ``reset``, else one drawn from the environment's generator.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ._rone import DoublePoleEpisode, SwarmEpisode


class _ProblemEnv(gymnasium.Env):
    """What rone's environments share: the variation space of the native episode
    ``self._episode`` and the conditions of a reset."""

    metadata = {"render_modes": []}

    def _describe(self, episode: Any) -> None:
        self._episode = episode
        self.parameters: list[str] = episode.parameters
        """The names of a condition's values, in order."""
        self.low = np.array(episode.low)
        self.high = np.array(episode.high)
        self.max_steps: int = episode.max_steps
        self.problem: dict[str, Any] = episode.description
        """The problem as a controller file describes it."""

    def _conditions(self, given: Any) -> np.ndarray:
        """The condition `given` (a sequence or a dict by name), checked against the
        variation space."""
        if isinstance(given, dict):
            unknown = sorted(set(given) - set(self.parameters))
            missing = [name for name in self.parameters if name not in given]
            if unknown or missing:
                raise ValueError(
                    f"conditions: unknown {unknown}, missing {missing}; "
                    f"expected the parameters {self.parameters}"
                )
            given = [given[name] for name in self.parameters]
        values = np.asarray(given, dtype=np.float64)
        if values.shape != (len(self.parameters),):
            raise ValueError(
                f"conditions: expected {len(self.parameters)} values "
                f"({', '.join(self.parameters)}), not an array of shape {values.shape}"
            )
        for name, value, low, high in zip(self.parameters, values, self.low, self.high):
            if not low <= value <= high:
                raise ValueError(
                    f"conditions: {name} = {value} is outside the variation space [{low}, {high}]"
                )
        return values

    def _start(self, seed: int | None, options: dict[str, Any] | None) -> np.ndarray:
        """Seeds the generator and returns the episode's condition (given, or drawn)."""
        super().reset(seed=seed)
        given = (options or {}).get("conditions")
        if given is None:
            return self.np_random.uniform(self.low, self.high)
        return self._conditions(given)

    def _info(self, conditions: np.ndarray) -> dict[str, Any]:
        return {"conditions": dict(zip(self.parameters, conditions.tolist()))}


class DoublePoleEnv(_ProblemEnv):
    """The double pole (rone's physics, to the bit): observation the cart's and poles'
    positions (with the velocities in ``variant="classic-markov"``), action the force's
    fraction in [-1, 1], reward 1 per balanced step and 0 for the failing one;
    terminated when a limit is crossed, truncated at ``max_steps``."""

    def __init__(self, **keys: Any) -> None:
        self._describe(DoublePoleEpisode(**keys))
        size = self._episode.observation_size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        conditions = self._start(seed, options)
        return self._episode.reset(conditions), self._info(conditions)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        value = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        observation, reward, terminated, truncated = self._episode.step(value)
        return observation, reward, terminated, truncated, {}


class SwarmForagingEnv(_ProblemEnv):
    """Swarm foraging (rone's world and senses, to the bit): observation every robot's
    15 inputs (robots × 15), action every robot's left and right wheel (fractions of
    the top speed) and front and rear LED (on above 0), robots × 4 in [-1, 1]; reward
    the items released in the nest in the step; truncated at ``max_steps``, never
    terminated."""

    def __init__(self, **keys: Any) -> None:
        self._describe(SwarmEpisode(**keys))
        robots, inputs = self._episode.robots, self._episode.observation_size
        self.robots: int = robots
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(robots, inputs), dtype=np.float64
        )
        self.action_space = spaces.Box(
            -1.0, 1.0, shape=(robots, self._episode.action_size), dtype=np.float64
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        conditions = self._start(seed, options)
        episode_seed = (options or {}).get("episode_seed", seed)
        if episode_seed is None:
            episode_seed = int(self.np_random.integers(2**63))
        info = {**self._info(conditions), "episode_seed": int(episode_seed)}
        return self._episode.reset(conditions, int(episode_seed)), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        actions = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0).reshape(-1)
        observation, released, last = self._episode.step(actions)
        return observation, released, False, last, {}


def register() -> None:
    """Registers the environments with Gymnasium (done on ``import rone``)."""
    for name, entry in [("DoublePole", "DoublePoleEnv"), ("SwarmForaging", "SwarmForagingEnv")]:
        if f"rone/{name}-v0" not in gymnasium.registry:
            gymnasium.register(id=f"rone/{name}-v0", entry_point=f"rone.gym:{entry}")
