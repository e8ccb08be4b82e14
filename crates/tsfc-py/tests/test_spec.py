"""Specs and models: names, shapes, dtypes, memberships, and errors that name their key."""
import numpy as np
import pytest

import tsfc


def test_quad_spec_lists_its_tables(root):
    spec = tsfc.load(root / "specs/quad.toml")
    assert spec.name == "quadrotor"
    assert "attitude" in spec.subsystems and "attitude_tw" in spec.designs
    assert spec.designs["attitude_tw"].subsystem == "attitude"
    assert spec.designs["attitude_pdlf"].theorem == "klug-pdlf"
    assert spec.subsystems["attitude_d"].time == "discrete"
    assert spec.subsystems["attitude_d"].period == pytest.approx(spec.parameters["Ta"])
    assert "tanaka-wang" in spec.scenarios["continuous"].runs


def test_model_arrays_have_the_documented_shapes_and_dtypes(root):
    model = tsfc.load(root / "specs/quad.toml").model("attitude")
    rules, n, m = model.rules, len(model.states), len(model.inputs)
    assert (rules, n, m) == (8, 6, 3)
    assert model.A.shape == (rules, n, n) and model.A.dtype == np.float64
    assert model.B.shape == (rules, n, m) and model.B.dtype == np.float64
    assert model.corners.shape == (rules, len(model.premises))


def test_model_matches_the_cli_model_report(root, cli):
    import json

    report = json.loads(cli("model", "specs/quad.toml", "--subsystem", "attitude", "--json").stdout)[0]
    model = tsfc.load(root / "specs/quad.toml").model("attitude")
    np.testing.assert_array_equal(model.A, np.array([r["A"] for r in report["rules"]]))
    np.testing.assert_array_equal(model.B, np.array([r["B"] for r in report["rules"]]))


def test_memberships_are_one_at_each_corner_and_sum_to_one(root):
    model = tsfc.load(root / "specs/quad.toml").model("attitude")
    np.testing.assert_array_equal(model.memberships(model.corners), np.eye(model.rules))
    rng = np.random.default_rng(1)
    lo = np.array([p.lo for p in model.premises])
    hi = np.array([p.hi for p in model.premises])
    z = lo + (hi - lo) * rng.random((50, len(lo)))
    h = model.memberships(z)
    assert h.shape == (50, model.rules)
    np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert (h >= 0).all()
    # the blend of the vertices at the center of the box is their mean
    center = model.memberships((lo + hi) / 2)
    np.testing.assert_allclose(center, np.full(model.rules, 1 / model.rules))


def test_memberships_refuse_the_wrong_number_of_premises(root):
    model = tsfc.load(root / "specs/quad.toml").model("attitude")
    with pytest.raises(tsfc.UsageError, match="one value per premise"):
        model.memberships([0.0, 0.0])


def test_controllability_report(root):
    model = tsfc.load(root / "examples/uncontrollable.toml").models()
    reports = [m.controllability() for m in model.values()]
    assert not all(r["all_controllable"] for r in reports)
    quad = tsfc.load(root / "specs/quad.toml").model("attitude").controllability()
    assert quad["all_controllable"] and len(quad["vertices"]) == 8


def test_spec_error_names_key_line_and_column():
    text = """
[signals]
states = ["x1", "x2"]
inputs = ["u"]

[subsystems.s]
states = ["x1", "x2"]
inputs = ["u"]
A = [[0, 1], [-1, "nosuchname"]]
B = [[0], [1]]
"""
    with pytest.raises(tsfc.SpecError) as e:
        tsfc.loads(text, name="mine.toml")
    assert e.value.file == "mine.toml"
    assert e.value.key == "subsystems.s.A (row 2, column 2)"
    assert e.value.line == 9 and e.value.column is not None
    assert "nosuchname" in str(e.value)


def test_toml_syntax_error_has_a_line():
    with pytest.raises(tsfc.SpecError) as e:
        tsfc.loads("[signals]\nstates = [\n", name="broken.toml")
    assert e.value.file == "broken.toml" and e.value.line is not None


def test_missing_file_is_a_read_error(tmp_path):
    with pytest.raises(tsfc.ReadError) as e:
        tsfc.load(tmp_path / "none.toml")
    assert e.value.file.endswith("none.toml")
    assert isinstance(e.value, OSError)


def test_unknown_subsystem_is_a_usage_error(root):
    with pytest.raises(tsfc.UsageError, match="unknown subsystem 'nope'"):
        tsfc.load(root / "specs/quad.toml").model("nope")


def test_from_dict_refuses_nan_naming_the_key():
    with pytest.raises(tsfc.SpecError) as e:
        tsfc.from_dict({"parameters": {"a": float("nan")}})
    assert e.value.key == "parameters.a"


def test_from_dict_checks_keys_like_a_file():
    spec = {
        "signals": {"states": ["x"], "inputs": ["u"]},
        "subsystems": {"s": {"states": ["x"], "inputs": ["u"], "A": [[-1]], "B": [[1]], "colour": 1}},
    }
    with pytest.raises(tsfc.SpecError, match="colour"):
        tsfc.from_dict(spec)


def test_validate_compares_with_the_plant(root):
    report = tsfc.load(root / "examples/pendulum.toml").validate(plant="nonlinear")
    assert report["subsystems"] and all(s["passed"] for s in report["subsystems"])
