"""Shared fixtures: the repository's specs and the tsfc CLI the answers are compared with."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """Runs the tsfc binary (TSFC_BIN, or the release build `.ci/run` makes first)."""
    binary = pathlib.Path(os.environ.get("TSFC_BIN", ROOT / "target" / "release" / "tsfc"))
    assert binary.exists(), f"{binary}: build the CLI first (cargo build --release) or set TSFC_BIN"

    def run(*args, check=True):
        done = subprocess.run([str(binary), *map(str, args)], cwd=ROOT, capture_output=True, text=True)
        if check:
            assert done.returncode == 0, f"tsfc {' '.join(map(str, args))}: {done.stderr}"
        return done

    return run


def without_timings(value):
    """A results/report structure with its wall and solve times removed (they differ per run)."""
    if isinstance(value, dict):
        return {
            k: without_timings(v)
            for k, v in value.items()
            if k not in ("solve_time_s", "wall_time_s", "setup_time_s")
        }
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value
