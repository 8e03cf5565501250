"""rone's problems as Gymnasium environments: ``rone/DoublePole-v0``.

``gymnasium.make("rone/DoublePole-v0", variant="extended")`` takes the keys of an
experiment file's ``[problem]`` section for the double pole. Each episode starts from an
environmental condition (the initial state, a point of the problem's variation space):
given as ``reset(options={"conditions": ...})`` (a sequence in the order of
``env.unwrapped.parameters``, or a dict by name), or else drawn uniformly from the space
with the environment's seeded generator. The rewards of an episode sum to the steps it
balanced, so ``sum / max_steps`` is the score rone's runs and ``rone eval`` give it.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ._rone import DoublePoleEpisode


class DoublePoleEnv(gymnasium.Env):
    """The double pole (rone's physics, to the bit): observation the cart's and poles'
    positions (with the velocities in ``variant="classic-markov"``), action the force's
    fraction in [-1, 1], reward 1 per balanced step and 0 for the failing one;
    terminated when a limit is crossed, truncated at ``max_steps``."""

    metadata = {"render_modes": []}

    def __init__(self, **keys: Any) -> None:
        self._episode = DoublePoleEpisode(**keys)
        self.parameters: list[str] = self._episode.parameters
        """The names of a condition's values, in order."""
        self.low = np.array(self._episode.low)
        self.high = np.array(self._episode.high)
        self.max_steps: int = self._episode.max_steps
        self.problem: dict[str, Any] = self._episode.description
        """The problem as a controller file describes it."""
        size = self._episode.observation_size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)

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

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        given = (options or {}).get("conditions")
        if given is None:
            conditions = self.np_random.uniform(self.low, self.high)
        else:
            conditions = self._conditions(given)
        observation = self._episode.reset(conditions)
        return observation, {"conditions": dict(zip(self.parameters, conditions.tolist()))}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        value = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        observation, reward, terminated, truncated = self._episode.step(value)
        return observation, reward, terminated, truncated, {}


def register() -> None:
    """Registers the environments with Gymnasium (done on ``import rone``)."""
    if "rone/DoublePole-v0" not in gymnasium.registry:
        gymnasium.register(id="rone/DoublePole-v0", entry_point="rone.gym:DoublePoleEnv")
