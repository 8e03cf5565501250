"""``rone.evolve``: rone's robust method on any Gymnasium environment.

The run loop is the library's (``rone run``'s): the conditions of a generation shared
by its candidates (NEE of them, changed with frequency F), the post-evaluation of each
generation's best on NVE fixed conditions, the budget counting every episode, the
fresh test at the end, checkpoints, and the same run folder and files. Only the
episodes run here, in Python, in worker processes (Python's GIL makes threads useless
for them): each is a pure function of the candidate and its condition (the condition's
values applied to the environment, which is then reset with the condition's episode
seed), so a run gives the same files on any number of workers.

An episode: ``apply(env, conditions)`` (or the conditions passed as reset options),
``env.reset(seed=episode_seed)``, then the network steps on each observation until the
episode terminates or is truncated; its score is the sum of the rewards. A ``Discrete(n)``
action is the index of the largest of the network's n outputs (ties: the first); a
``Box`` action is each output y in [-1, 1] mapped to [low, high] of its dimension (an
unbounded dimension gets y as it is), then clipped to the bounds.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import traceback
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ._rone import Network, WorkerError, run_external
from .runs import Run, read_run

#: How a condition is given to the environment: "reset-options" passes it as
#: ``env.reset(options={"conditions": {name: value, ...}})`` (rone's own environments
#: read it so); a function ``apply(env, conditions)`` is called with it before each reset.
Apply = Callable[[Any, dict[str, float]], None] | str


def _make(env: Any, env_kwargs: Mapping[str, Any]) -> Any:
    """The environment: ``gymnasium.make(env, **env_kwargs)`` for an id, else ``env(**env_kwargs)``."""
    if isinstance(env, str):
        import gymnasium

        return gymnasium.make(env, **env_kwargs)
    return env(**env_kwargs)


def _describe_spaces(instance: Any) -> tuple[int, int, tuple]:
    """The observation size, the action size and the action's description (picklable)
    of a Gymnasium environment."""
    from gymnasium import spaces

    observation_space, action_space = instance.observation_space, instance.action_space
    if not isinstance(observation_space, spaces.Box):
        raise TypeError(
            f"rone.evolve: the observation space is {observation_space}; rone's networks "
            "read a Box (flattened), so wrap the environment (gymnasium.wrappers."
            "FlattenObservation) first"
        )
    observations = int(np.prod(observation_space.shape, dtype=np.int64))
    if isinstance(action_space, spaces.Discrete):
        return observations, int(action_space.n), ("discrete", int(action_space.start))
    if isinstance(action_space, spaces.Box):
        low = np.asarray(action_space.low, dtype=np.float64).ravel()
        high = np.asarray(action_space.high, dtype=np.float64).ravel()
        box = ("box", low, high, action_space.shape, action_space.dtype)
        return observations, low.size, box
    raise TypeError(
        f"rone.evolve: the action space is {action_space}; rone drives Discrete "
        "(the largest output's index) and Box (outputs mapped to the bounds) actions"
    )


def _action(description: tuple) -> Callable[[np.ndarray], Any]:
    """The function from the network's outputs to the environment's action."""
    if description[0] == "discrete":
        start = description[1]
        return lambda outputs: start + int(np.argmax(outputs))
    _, low, high, shape, dtype = description
    bounded = np.isfinite(low) & np.isfinite(high)
    scale = np.where(bounded, (high - low) / 2.0, 1.0)
    middle = np.where(bounded, (high + low) / 2.0, 0.0)
    return lambda outputs: np.clip(middle + scale * outputs, low, high).astype(dtype).reshape(shape)


class _Episodes:
    """Runs episodes on one environment: what each worker process (or, with
    ``workers=0``, this process) does."""

    def __init__(self, env, env_kwargs, names, apply, action, max_steps):
        self.env = _make(env, env_kwargs)
        self.names = names
        self.apply = apply
        self.act = _action(action)
        self.max_steps = max_steps
        self.bodies: list[str] = []
        self.values: list[list[float]] = []
        self.seeds: list[int] = []
        self.networks: dict[int, Network] = {}

    def batch(self, bodies, values, seeds):
        """The candidates and conditions of the next tasks."""
        self.bodies, self.values, self.seeds = bodies, values, seeds
        self.networks = {}

    def episode(self, genome: int, column: int) -> float:
        """The score of candidate `genome` on condition `column` of the batch."""
        network = self.networks.get(genome)
        if network is None:
            network = self.networks[genome] = Network.from_json(self.bodies[genome])
        conditions = dict(zip(self.names, self.values[column]))
        options = None
        if self.apply == "reset-options":
            options = {"conditions": conditions}
        elif self.apply is not None:
            self.apply(self.env, conditions)
        network.reset()
        observation, _ = self.env.reset(seed=self.seeds[column], options=options)
        total, steps = 0.0, 0
        while True:
            outputs = network.step(np.asarray(observation, dtype=np.float64).ravel())
            observation, reward, terminated, truncated, _ = self.env.step(self.act(outputs))
            total += float(reward)
            steps += 1
            if terminated or truncated or steps == self.max_steps:
                return total

    def describe(self, genome: int, column: int) -> str:
        """The episode, for an error message."""
        conditions = dict(zip(self.names, self.values[column]))
        return (
            f"candidate {genome} on condition {column} ({conditions}, "
            f"episode seed {self.seeds[column]})"
        )


def _worker(connection, arguments) -> None:
    """A worker process: makes the environment, then runs the tasks it is sent until
    it is sent None. Ctrl-C is the main process's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        episodes = _Episodes(*arguments)
    except BaseException:
        connection.send(("failed", traceback.format_exc()))
        return
    connection.send(("ready", os.getpid()))
    while (message := connection.recv()) is not None:
        if message[0] == "batch":
            episodes.batch(*message[1:])
            continue
        _, task, genome, start, end = message
        column = start
        try:
            scores = []
            for column in range(start, end):
                scores.append(episodes.episode(genome, column))
        except BaseException:
            connection.send(("error", task, episodes.describe(genome, column), traceback.format_exc()))
        else:
            connection.send(("scores", task, scores))


class _Pool:
    """The worker processes of a run, or this process (``workers=0``)."""

    #: Tasks a worker holds at once, so that it never waits for the next.
    IN_FLIGHT = 2

    def __init__(self, workers: int, arguments: tuple):
        self.count = workers
        self.arguments = arguments
        self.workers = []
        self.local = None

    def start(self) -> None:
        """Starts the workers, each making its environment (or makes this process's)."""
        if self.count == 0:
            self.local = _Episodes(*self.arguments)
            return
        context = multiprocessing.get_context("spawn")
        try:
            for index in range(self.count):
                mine, theirs = context.Pipe()
                process = context.Process(
                    target=_worker,
                    args=(theirs, self.arguments),
                    name=f"rone-worker-{index}",
                    daemon=True,
                )
                try:
                    process.start()
                except (pickle.PicklingError, AttributeError, TypeError) as error:
                    raise TypeError(
                        "rone.evolve: with workers ≥ 1, the environment, env_kwargs and apply "
                        "must be picklable (a Gymnasium id, functions defined at a module's top "
                        f"level, functools.partial of them): {error}; workers=0 runs the "
                        "episodes in this process"
                    ) from error
                finally:
                    theirs.close()
                self.workers.append((index, process, mine))
            for index, process, connection in self.workers:
                reply = self._receive(index, process, connection, "starting")
                if reply[0] == "failed":
                    raise WorkerError(
                        f"rone.evolve: worker {index} could not make the environment:\n{reply[1]}"
                    )
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _died(index, process, doing) -> WorkerError:
        process.join(1)
        return WorkerError(
            f"rone.evolve: worker {index} (pid {process.pid}) died while {doing}, "
            f"exit code {process.exitcode}"
        )

    @classmethod
    def _receive(cls, index, process, connection, doing):
        """The next message of a worker; a WorkerError if it died."""
        try:
            return connection.recv()
        except (EOFError, OSError):
            raise cls._died(index, process, doing) from None

    @classmethod
    def _send(cls, index, process, connection, message, doing):
        """Sends a worker `message`; a WorkerError if it died."""
        try:
            connection.send(message)
        except OSError:
            raise cls._died(index, process, doing) from None

    def run(self, bodies, values, seeds, block) -> list[float]:
        """The scores of every candidate (`bodies`, controller bodies in JSON) on every
        condition (`values`, `seeds`), row by row; tasks of `block` conditions."""
        columns = len(seeds)
        tasks = [
            (genome, start, min(start + block, columns))
            for genome in range(len(bodies))
            for start in range(0, columns, block)
        ]
        if self.local is not None:
            self.local.batch(bodies, values, seeds)
            scores = []
            for genome, start, end in tasks:
                for column in range(start, end):
                    try:
                        scores.append(self.local.episode(genome, column))
                    except Exception as error:
                        raise WorkerError(
                            f"rone.evolve: the episode of {self.local.describe(genome, column)} "
                            f"raised:\n{traceback.format_exc()}"
                        ) from error
            return scores
        results: list[list[float] | None] = [None] * len(tasks)
        for index, process, connection in self.workers:
            self._send(index, process, connection, ("batch", bodies, values, seeds), "waiting")
        queue = iter(enumerate(tasks))
        busy: dict[Any, tuple[int, Any, Any, list[int]]] = {}

        def running(held: list[int]) -> str:
            """What a worker holding the tasks `held` is doing."""
            if not held:
                return "waiting for a task"
            return "running " + "; ".join(
                f"candidate {tasks[t][0]} on conditions {tasks[t][1]} to {tasks[t][2] - 1}"
                for t in held
            )

        def give(worker) -> None:
            index, process, connection = worker
            held = busy.setdefault(connection, (index, process, connection, []))[3]
            for task, (genome, start, end) in queue:
                message = ("task", task, genome, start, end)
                self._send(index, process, connection, message, running(held))
                held.append(task)
                if len(held) == self.IN_FLIGHT:
                    break
            if not held:
                del busy[connection]

        for worker in self.workers:
            give(worker)
        while busy:
            sentinels = {process.sentinel: connection for index, process, connection, _ in busy.values()}
            for ready in multiprocessing.connection.wait([*busy, *sentinels]):
                connection = sentinels.get(ready, ready)
                if connection not in busy:
                    continue
                index, process, _, held = busy[connection]
                message = self._receive(index, process, connection, running(held))
                if message[0] == "error":
                    raise WorkerError(
                        f"rone.evolve: the episode of {message[2]} raised in worker {index}:\n{message[3]}"
                    )
                results[message[1]] = message[2]
                held.remove(message[1])
                give((index, process, connection))
        return [score for scores in results for score in scores]

    def close(self) -> None:
        """Stops the workers."""
        for _, process, connection in self.workers:
            try:
                connection.send(None)
            except OSError:
                pass
        for _, process, connection in self.workers:
            process.join(5)
            if process.is_alive():
                process.terminate()
                process.join()
            connection.close()
        self.workers = []
        if self.local is not None:
            self.local.env.close()
            self.local = None


def evolve(
    env: str | Callable[..., Any],
    variation: Mapping[str, tuple[float, float]] | None = None,
    apply: Apply | None = None,
    *,
    out: str | os.PathLike[str],
    seed: int = 1,
    workers: int = 1,
    algorithm: str | Mapping[str, Any] = "xnes",
    controller: Mapping[str, Any] | None = None,
    method: Mapping[str, Any] | None = None,
    run: Mapping[str, Any] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    max_steps: int | None = None,
    resume: bool = False,
    force: bool = False,
    callback: Callable[[dict[str, Any]], None] | None = None,
) -> Run:
    """Evolves a controller of the Gymnasium environment `env` with rone's robust
    method, writing the run folder `out`, and returns it read (``rone.read_run``).

    - `env`: a Gymnasium id (``gymnasium.make(env, **env_kwargs)``) or a function that
      returns an environment (``env(**env_kwargs)``); with ``workers ≥ 1`` it, `apply`
      and `env_kwargs` must be picklable (module-level functions).
    - `variation`: the environmental parameters varied between episodes, name →
      (low, high), in order; `apply` says how a condition reaches the environment:
      a function ``apply(env, conditions: dict)`` called before each reset, or
      ``"reset-options"`` (``env.reset(options={"conditions": conditions})``). With no
      variation, episodes differ by their seed only.
    - `algorithm`: a name (``"xnes"``, ``"snes"``, ``"cmaes"``, ``"sss"``,
      ``"openai-es"``, ``"pgpe"``, ``"neat"``) or a dict of the ``[algorithm]`` keys with its
      ``name``; `controller`, `method` and `run`: dicts of the ``[controller]``,
      ``[method]`` and ``[run]`` keys (``run`` without ``seed`` and ``threads``, which are
      `seed` and `workers`). Unknown keys and bad values raise a ValueError naming them.
    - `workers`: worker processes (0: episodes in this process); the files are the same
      for any number.
    - `max_steps`: an episode's last step, beyond the environment's own limit.
    - `resume`: continue the run in `out` from its checkpoint (or start it if `out` has
      no run; a finished run of the same experiment is returned as it is); `force`:
      replace a run folder in `out`.
    - `callback`: called after each generation with its row of generations.csv (a
      dict, with the budget); an exception it raises stops the run after a checkpoint.

    A worker's exception or death, or Ctrl-C, stops the run with a checkpoint of it
    before the generation under way (``resume=True`` continues it) and raises
    ``rone.WorkerError`` (or the KeyboardInterrupt). Fitness is maximised: the score of
    an episode is its return.

    With ``workers ≥ 1`` on a platform that starts processes by spawning (every one
    here: rone asks for "spawn"), a script must call ``evolve`` under
    ``if __name__ == "__main__":``.
    """
    if resume and force:
        raise ValueError("rone.evolve: resume=True and force=True: choose one")
    if not isinstance(workers, int) or isinstance(workers, bool) or not 0 <= workers <= 1024:
        raise ValueError(f"rone.evolve: workers = {workers!r} is not allowed: expected 0 to 1024")
    if max_steps is not None and (not isinstance(max_steps, int) or max_steps < 1):
        raise ValueError(
            f"rone.evolve: max_steps = {max_steps!r} is not allowed: expected a positive int or None"
        )
    variation = dict(variation or {})
    if variation and apply is None:
        raise ValueError(
            "rone.evolve: a variation needs apply: a function apply(env, conditions) called "
            'before each reset, or "reset-options" to pass the conditions to env.reset'
        )
    if isinstance(apply, str) and apply != "reset-options":
        raise ValueError(
            f'rone.evolve: apply = {apply!r} is not allowed: expected a function or "reset-options"'
        )
    parameters = []
    for name, bounds in variation.items():
        try:
            low, high = (float(bound) for bound in bounds)
        except (TypeError, ValueError):
            raise ValueError(
                f"rone.evolve: variation[{name!r}] = {bounds!r} is not allowed: expected (low, high)"
            ) from None
        parameters.append({"name": str(name), "low": low, "high": high})
    env_kwargs = dict(env_kwargs or {})
    run = dict(run or {})
    for key, instead in (("seed", "seed"), ("threads", "workers")):
        if key in run:
            raise ValueError(f"rone.evolve: run[{key!r}] is given as the argument {instead}=")
    instance = _make(env, env_kwargs)
    try:
        observations, actions, action = _describe_spaces(instance)
    finally:
        instance.close()
    target = getattr(env, "func", env)  # a functools.partial's function
    name = env if isinstance(env, str) else (
        f"{getattr(target, '__module__', '')}.{getattr(target, '__qualname__', type(target).__name__)}"
    )
    if env_kwargs:
        name += "(" + ", ".join(f"{key}={value!r}" for key, value in sorted(env_kwargs.items())) + ")"
    sections: dict[str, Any] = {
        "problem": {
            "name": "external",
            "environment": name,
            "observations": observations,
            "actions": actions,
            "parameters": parameters,
        },
        "algorithm": {"name": algorithm} if isinstance(algorithm, str) else dict(algorithm),
        "method": dict(method or {}),
        "run": {**run, "seed": seed, "threads": max(workers, 1)},
    }
    if controller is not None:
        sections["controller"] = dict(controller)
    arguments = (env, env_kwargs, [p["name"] for p in parameters], apply, action, max_steps or 0)
    pool = _Pool(workers, arguments)
    try:
        run_external(sections, os.fspath(out), pool, workers, resume, force, callback)
    finally:
        pool.close()
    return read_run(out)
