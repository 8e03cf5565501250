"""rone: robust neuroevolution, from Rust.

The ask/tell optimizers (``XNES``, ``SNES``, ``CMAES``, ``SSS``, ``OpenAIES``,
``PGPE``: ``OPTIMIZERS`` names them, each class's ``summary`` says what it is) take the
keys of a rone experiment file's ``[algorithm]`` section as keyword arguments;
``Network`` steps a controller of rone's layout and ``load_controller`` reads a saved
one (a run's ``best.json``); ``read_run`` reads a whole run folder; ``evolve`` runs
rone's robust method on any Gymnasium environment, its episodes in worker processes.

Fitness is MAXIMISED everywhere in rone: ``tell`` wants higher-is-better numbers
(pycma minimises; tell rone ``-f``).

    >>> import numpy as np, rone
    >>> es = rone.CMAES(dim=10, seed=1, x0=np.full(10, 3.0), sigma0=2.0)
    >>> X = es.ask()                     # shape (λ, 10)
    >>> es.tell(-(X ** 2).sum(axis=1))   # maximise -f
"""

from ._rone import (
    CMAES,
    OPTIMIZERS,
    PGPE,
    SNES,
    SSS,
    XNES,
    Network,
    OpenAIES,
    Optimizer,
    WorkerError,
    __version__,
    load_controller,
)
from .evolve import evolve
from .runs import Run, read_run

try:
    import gymnasium as _gymnasium
except ImportError:  # the environments need Gymnasium; the rest does not
    pass
else:
    from .gym import register as _register

    _register()
    del _gymnasium, _register

__all__ = [
    "CMAES",
    "OPTIMIZERS",
    "PGPE",
    "SNES",
    "SSS",
    "XNES",
    "Network",
    "OpenAIES",
    "Optimizer",
    "Run",
    "WorkerError",
    "__version__",
    "evolve",
    "load_controller",
    "read_run",
]
