"""Reading a run folder that `rone run` (or `rone.evolve`) wrote: its config.toml,
summary.json, generations.csv and best.json."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import pathlib
from typing import Any

import numpy as np

from ._rone import Network, load_controller, toml_loads


@dataclasses.dataclass
class Run:
    """A run folder, read: what its files hold."""

    folder: pathlib.Path
    """The folder."""
    config: dict[str, Any]
    """The experiment as it ran (config.toml, every key resolved)."""
    summary: dict[str, Any] | None
    """summary.json: the best performance, the test, the seconds; None while the run is
    unfinished."""
    generations: Any
    """generations.csv: a pandas DataFrame when pandas is installed, else a dict of
    numpy arrays by column (an empty cell, such as NEAT's step size, is NaN)."""
    best: Network | None
    """The chosen controller (best.json), None before the first generation ends."""


def _columns(path: pathlib.Path) -> dict[str, np.ndarray]:
    """The columns of a CSV file of numbers: int64 where every value is an integer."""
    with open(path, newline="", encoding="utf-8") as file:
        rows = list(csv.reader(file))
    if not rows:
        raise ValueError(f"{path}: empty, expected a header line")
    header, body = rows[0], rows[1:]
    columns = {}
    for index, name in enumerate(header):
        cells = [row[index] if index < len(row) else "" for row in body]
        try:
            columns[name] = np.array([int(cell) for cell in cells], dtype=np.int64)
        except ValueError:
            try:
                columns[name] = np.array(
                    [float(cell) if cell else np.nan for cell in cells], dtype=np.float64
                )
            except ValueError as error:
                raise ValueError(f"{path}: column {name!r} is not numbers: {error}") from None
    return columns


def read_run(path: str | os.PathLike[str]) -> Run:
    """The run folder at `path`: its config, summary (None if unfinished), generations
    (a pandas DataFrame if pandas is installed, else a dict of numpy arrays) and best
    controller (None if there is none yet)."""
    folder = pathlib.Path(path)
    config_path = folder / "config.toml"
    if not config_path.is_file():
        raise FileNotFoundError(f"{folder}: not a run folder: it has no config.toml")
    config = toml_loads(config_path.read_text(encoding="utf-8"), str(config_path))
    summary_path = folder / "summary.json"
    summary = None
    if summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as error:
            raise ValueError(f"{summary_path}: not valid JSON: {error}") from None
    csv_path = folder / "generations.csv"
    try:
        import pandas
    except ImportError:
        generations = _columns(csv_path) if csv_path.is_file() else {}
    else:
        generations = pandas.read_csv(csv_path) if csv_path.is_file() else pandas.DataFrame()
    best_path = folder / "best.json"
    best = load_controller(best_path) if best_path.is_file() else None
    return Run(folder=folder, config=config, summary=summary, generations=generations, best=best)
