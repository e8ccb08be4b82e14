"""Sweeps and maps from Python: arrays in grid order, equal to the CLI's files; the GIL is
released during long calls."""
import json
import threading

import numpy as np

import tsfc
from conftest import without_timings


def test_sweep_equals_the_cli_and_is_shaped_by_the_grid(root, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(root)
    out = tmp_path / "sweep"
    cli("sweep-ts", "examples/minimal_discrete.toml", "--design", "pdlf",
        "--design-periods", "0.02,0.05,0.1", "--actual-periods", "0.05,0.2", "-o", out)
    sweep = tsfc.sweep_ts(tsfc.load("examples/minimal_discrete.toml"), "pdlf",
                          [0.02, 0.05, 0.1], [0.05, 0.2])
    assert without_timings(sweep.raw) == without_timings(json.loads((out / f"{out.name}.json").read_text()))
    assert sweep.verdict.shape == (3, 2) and sweep.rho_local.shape == (3, 2)
    for p in sweep.raw["points"]:
        i = list(sweep.design_periods).index(p["t_design"])
        j = list(sweep.actual_periods).index(p["t_actual"])
        assert sweep.verdict[i, j] == p["verdict"]
    stable = sweep.verdict == "stable"
    assert (sweep.rho_local[stable] < 1).all()


def test_map_equals_the_cli(root, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(root)
    out = tmp_path / "map"
    cli("map", "examples/relaxation_benchmark.toml", "--param", "a=0:10:5", "--param", "b=0:1000:500", "-o", out)
    fmap = tsfc.map(tsfc.load("examples/relaxation_benchmark.toml"),
                    {"a": [0, 5, 10], "b": [0, 500, 1000]})
    assert without_timings(fmap.raw) == without_timings(json.loads((out / f"{out.name}.json").read_text()))
    assert fmap.params == ("a", "b")
    for d in fmap.designs:
        assert fmap.cells[d].shape == (3, 3) and fmap.feasible[d].dtype == bool
    assert (fmap.feasible["tanaka_wang"] <= fmap.feasible["tuan"]).all()


def test_long_calls_release_the_gil(root):
    spec = tsfc.load(root / "examples/minimal_discrete.toml")
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)
            done.wait(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    try:
        tsfc.sweep_ts(spec, "pdlf", list(np.linspace(0.01, 0.2, 40)))
    finally:
        done.set()
        counter.join()
    # with the GIL held for the whole sweep the counter could not have run in between
    assert len(ticks) > 20
