"""Synthesis from Python agrees with the CLI's results file, and verdicts are not exceptions."""
import json

import numpy as np
import pytest

import tsfc
from conftest import without_timings


def test_results_json_equals_the_cli_results_file(root, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(root)
    designs = ["attitude_tw", "altitude_dr", "attitude_pdlf", "altitude_mpc"]
    out = tmp_path / "quad.results.json"
    cli("synth", "specs/quad.toml", *[a for d in designs for a in ("--design", d)], "-o", out)
    res = tsfc.synth(tsfc.load("specs/quad.toml"), designs=designs)
    assert without_timings(json.loads(res.to_json())) == without_timings(json.loads(out.read_text()))
    assert res.to_json().endswith("}\n")


def test_design_result_arrays(root):
    res = tsfc.synth(tsfc.load(root / "specs/quad.toml"), designs=["attitude_tw"])
    d = res["attitude_tw"]
    assert d.verdict is tsfc.Verdict.FEASIBLE and d.verified
    assert d.K.shape == (8, 3, 6) and d.K.dtype == np.float64
    assert set(d.lyapunov) >= {"X", "P"}
    P = d.lyapunov["P"]
    assert P.shape == (6, 6) and np.linalg.eigvalsh((P + P.T) / 2).min() > 0
    # every local loop A_i - B_i K_i of a verified Theorem 1 design is stable
    for i, poles in enumerate(d.local_poles):
        assert poles.dtype == np.complex128
        np.testing.assert_allclose(
            np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(d.A[i] - d.B[i] @ d.K[i])), atol=1e-8
        )
        assert poles.real.max() < 0
    assert "stays in it" in d.certified_region["scope"]
    assert d.solver["status"] in ("solved", "almost-solved")
    assert d.solver["name"] == "tsfc-ipm"
    # the condition-number bound t is certified near-optimal by a checked dual point
    o = d.optimality
    assert o["minimized"] == "t" and o["objective"] == pytest.approx(d.solver["objective"], rel=1e-9)
    assert o["lower_bound"] <= o["objective"] and 0 <= o["relative_gap"] < 1e-5


def test_constant_term_and_equilibrium_input(root):
    res = tsfc.synth(tsfc.load(root / "specs/quad.toml"), designs=["attitude_tw", "altitude_tw"])
    assert res["attitude_tw"].c is None and res["attitude_tw"].equilibrium_input is None
    d = res["altitude_tw"]
    assert d.c.shape == (2, 3) and d.equilibrium_input.shape == (2, 1)
    # the hover thrust holds z'' = -cc U1 / m + g at x = 0 in each rule (plant rows z, dz)
    for i in range(2):
        np.testing.assert_allclose(d.B[i][:2] @ d.equilibrium_input[i] + d.c[i][:2], 0, atol=1e-12)
    assert d.equilibrium_input[0, 0] == pytest.approx(0.486 * 9.81, rel=1e-12)


def test_infeasible_is_a_verdict_not_an_exception(root):
    res = tsfc.synth(tsfc.load(root / "examples/input_flip_infeasible.toml"))
    assert len(res) > 0
    for d in res:
        assert d.verdict is tsfc.Verdict.INFEASIBLE and d.verdict == "infeasible"
        assert not d.verified and d.K is None
        # an infeasibility verdict rests on a Farkas certificate that tsfc checked
        assert d.infeasibility["outcome"] == "certified"
        assert d.infeasibility["value"] < 0
        assert d.infeasibility["radius"] is None or d.infeasibility["radius"] > 1e6


def test_unknown_design_is_a_usage_error(root):
    with pytest.raises(tsfc.UsageError, match="nope"):
        tsfc.synth(tsfc.load(root / "specs/quad.toml"), designs=["nope"])


def test_save_read_verify_and_codegen(root, tmp_path):
    res = tsfc.synth(tsfc.load(root / "examples/minimal_discrete.toml"))
    path = tmp_path / "r.json"
    res.save(path)
    assert path.read_text() == res.to_json()
    again = tsfc.read_results(path)
    assert [c["passed"] for c in again.verify()] == [True]
    files = again.codegen(lang="c")
    assert any(name.endswith(".c") for name in files) and any(name.endswith(".h") for name in files)


def test_verify_against_a_spec_names_a_plant_that_differs(root):
    spec = tsfc.load(root / "examples/minimal_continuous.toml")
    res = tsfc.synth(spec)
    [check] = res.verify(spec)
    assert check["passed"] and check["spec_match"]["passed"]
    assert "spec_match" not in res.verify()[0]
    data = json.loads(res.to_json())
    data["spec"]["parameters"]["mu"] = 1.5
    [check] = tsfc.Results(json.dumps(data)).verify(spec)
    assert not check["spec_match"]["passed"]
    assert check["spec_match"]["differences"] == ["parameter mu is 1.5e0 in the file, 1e0 from the spec"]
    assert res.codegen(lang="c", spec=spec)
    with pytest.raises(tsfc.RefusedError, match="parameter mu is 1.5e0"):
        tsfc.Results(json.dumps(data)).codegen(lang="c", spec=spec)


def test_a_corrupted_results_file_is_refused(root, tmp_path):
    res = tsfc.synth(tsfc.load(root / "examples/minimal_discrete.toml"))
    data = json.loads(res.to_json())
    data["designs"][0]["rules"][0]["K"] = [[1.0]]  # wrong shape
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(tsfc.ResultsError) as e:
        tsfc.read_results(path)
    assert e.value.file == str(path)


def test_edited_gains_fail_reverification(root):
    res = tsfc.synth(tsfc.load(root / "examples/minimal_continuous.toml"))
    data = json.loads(res.to_json())
    data["designs"][0]["rules"][0]["K"] = [[-50.0, -50.0]]  # destabilizing
    checks = tsfc.Results(json.dumps(data)).verify()
    assert checks and not checks[0]["passed"]


def test_cross_loops_and_the_rule_cap(root):
    spec = tsfc.load(root / "specs/quad.toml")
    summary = json.loads(tsfc.synth(spec, ["attitude_tw"]).to_json())["designs"][0]["verification"]
    full = json.loads(tsfc.synth(spec, ["attitude_tw"], cross_loops="full").to_json())["designs"][0]["verification"]
    assert summary["cross_poles"] is None and len(full["cross_poles"]) == 8 * 7
    worst = max(loop["max_real"] for loop in full["cross_poles"])
    assert summary["worst_cross_loop"]["max_real"] == pytest.approx(worst, rel=1e-12)
    with pytest.raises(tsfc.SpecError, match="max-rules"):
        tsfc.synth(spec, ["attitude_tw"], max_rules=4)
    with pytest.raises(tsfc.UsageError, match="cross_loops"):
        tsfc.synth(spec, ["attitude_tw"], cross_loops="all")
