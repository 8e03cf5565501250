"""What the tests share: the rone command-line binary the Python results are compared with."""

import os
import pathlib
import subprocess

import pytest

REPOSITORY = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def rone_cli():
    """A function running the `rone` binary (RONE_BIN, else the repository's build) with
    arguments, returning its standard output."""
    candidates = [os.environ.get("RONE_BIN")] if os.environ.get("RONE_BIN") else [
        REPOSITORY / "target" / "debug" / "rone",
        REPOSITORY / "target" / "release" / "rone",
    ]
    binary = next((pathlib.Path(c) for c in candidates if pathlib.Path(c).is_file()), None)
    if binary is None:
        pytest.fail(
            "the rone binary is needed to compare with: build it (cargo build -p rone-cli) "
            "or set RONE_BIN to its path"
        )

    def run(*args):
        done = subprocess.run(
            [str(binary), *map(str, args)], capture_output=True, text=True, check=False
        )
        assert done.returncode == 0, done.stderr
        return done.stdout

    return run
