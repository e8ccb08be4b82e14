"""Simulation from Python: numpy time series equal to the CLI's, metrics and verdicts."""
import csv
import json

import numpy as np
import pytest

import tsfc
from conftest import without_timings


def test_time_series_and_summary_equal_the_cli(root, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(root)
    out = tmp_path / "sim"
    cli("simulate", "examples/pendulum.toml", "--scenario", "from_60deg_bounded", "-o", out)
    sim = tsfc.simulate(tsfc.load("examples/pendulum.toml"), "from_60deg_bounded")
    summary = json.loads((out / "summary.json").read_text())
    assert without_timings(summary["runs"]) == without_timings(sim.raw["runs"])
    for run in sim:
        with open(out / f"timeseries_{run.label}.csv") as f:
            rows = list(csv.reader(f))
        assert tuple(rows[0]) == run.columns
        np.testing.assert_allclose(run.data, np.array(rows[1:], dtype=float), rtol=1e-9, atol=1e-12)


def test_run_arrays_and_verdict(root):
    sim = tsfc.simulate(tsfc.load(root / "examples/pendulum.toml"), "from_60deg")
    assert sim.passed and len(sim) >= 1
    run = next(iter(sim))
    assert run.data.dtype == np.float64 and run.data.shape == (run.t.size, len(run.columns))
    assert (np.diff(run.t) > 0).all() and run.t[-1] == pytest.approx(sim.duration)
    x1 = run["x1"]
    assert abs(x1[0]) == pytest.approx(np.pi / 3, rel=1e-9) and abs(x1[-1]) < abs(x1[0])
    assert run.integration["method"] in ("esdirk34", "tsit45", "rk4")


def test_unknown_run_and_bad_integrator_are_usage_errors(root):
    spec = tsfc.load(root / "examples/pendulum.toml")
    with pytest.raises(tsfc.UsageError, match="no run 'nope'"):
        tsfc.simulate(spec, "from_60deg", run="nope")
    with pytest.raises(tsfc.UsageError, match="unknown integrator"):
        tsfc.simulate(spec, "from_60deg", integrator="euler")
    sim = tsfc.simulate(spec, "from_60deg")
    with pytest.raises(tsfc.UsageError, match="no column 'nope'"):
        next(iter(sim))["nope"]
