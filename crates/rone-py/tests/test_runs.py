"""rone.read_run on a folder that `rone run` wrote."""

import numpy as np
import pytest

import rone


def test_a_run_folder_reads_back_whole(rone_cli, tmp_path):
    folder = tmp_path / "run"
    rone_cli("run", "--set", "method.budget=30000", "--seed", 4, "--out", folder)
    run = rone.read_run(folder)
    assert run.config["algorithm"]["name"] == "xnes"
    assert run.config["method"]["budget"] == 30000
    assert run.summary["seed"] == 4
    generations = run.generations
    if isinstance(generations, dict):
        columns = generations
    else:  # pandas
        columns = {name: generations[name].to_numpy() for name in generations.columns}
    assert len(columns["generation"]) == run.summary["generations"]
    assert columns["generation"].dtype == np.int64
    assert columns["evaluations"][-1] <= run.summary["evaluations"]
    assert np.nanmax(columns["best_performance"]) == run.summary["best_performance"]
    assert run.best.record["performance"] == run.summary["best_performance"]
    assert run.best.kind == "fully-recurrent" and run.best.inputs == 3


def test_a_folder_that_is_not_a_run_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="not a run folder"):
        rone.read_run(tmp_path)
    (tmp_path / "config.toml").write_text("[method\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        rone.read_run(tmp_path)
