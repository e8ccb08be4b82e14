"""Models from arrays and the theorems as functions: the relaxation benchmark in a few lines."""
import numpy as np
import pytest

import tsfc


def benchmark(a, b):
    A = [[[1.59, -7.29], [0.01, 0]], [[0.02, -4.64], [0.35, 0.21]], [[-a, -4.33], [0, 0.05]]]
    B = [[[1], [0]], [[8], [0]], [[-b + 6], [-1]]]
    return tsfc.TSModel(A=A, B=B)


def test_vertex_model_from_arrays_equals_the_spec_file(root):
    from_file = tsfc.load(root / "examples/relaxation_benchmark.toml").model("bench")
    model = benchmark(5, 500)
    np.testing.assert_array_equal(model.A, from_file.A)
    np.testing.assert_array_equal(model.B, from_file.B)


def test_theorem_function_equals_the_spec_design(root):
    spec = tsfc.load(root / "examples/relaxation_benchmark.toml")
    from_file = tsfc.synth(spec)
    for name, relaxation in [("tanaka_wang", None), ("tuan", "tuan")]:
        d = tsfc.tanaka_wang(benchmark(5, 500), relaxation=relaxation)
        assert d.verdict == from_file[name].verdict
        if d.K is not None:
            np.testing.assert_allclose(d.K, from_file[name].K, rtol=1e-9, atol=1e-12)


def test_relaxation_map_in_a_few_lines():
    # docs/commands/map.md: with the matrices as written, both are feasible at a = -6,
    # b = -500; only Tuan's relaxation at a = b = 0; neither at a = 5, b = 500.
    found = {}
    for a, b in [(-6, -500), (0, 0), (5, 500)]:
        m = benchmark(a, b)
        found[a, b] = (tsfc.tanaka_wang(m).verified, tsfc.tanaka_wang(m, relaxation="tuan").verified)
    assert found == {(-6, -500): (True, True), (0, 0): (False, True), (5, 500): (False, False)}


def test_premises_give_exact_vertices_and_memberships():
    A = np.array([[[0, 1], [-2, -1]], [[0, 1], [1, -1]]], dtype=float)
    model = tsfc.TSModel(A=A, B=[[0], [1]], premises={"x1": (-1, 2)})
    np.testing.assert_array_equal(model.A, A)
    assert model.exactness["max_rel_error"] <= 1e-12
    np.testing.assert_allclose(model.memberships([0.5]), [0.5, 0.5])
    np.testing.assert_allclose(model.memberships([2.0]), [1.0, 0.0])


def test_constrained_design_from_python():
    A = np.array([[[0, 1], [-2, -1]], [[0, 1], [1, -1]]], dtype=float)
    model = tsfc.TSModel(A=A, B=[[0], [1]], premises={"x1": (-1, 1)})
    d = tsfc.tanaka_wang(model, alpha=0.5, input_bounds=[[-5, 5]], box=True, maximize_step="x1")
    assert d.verified
    region = d.certified_region
    peak = region["peak_inputs"][0]
    assert peak["input"] == "u1" and peak["peak"] <= 5 * (1 + 1e-6)
    # the certified set stays in the premise box and, maximizing along x1, reaches its face
    x1 = next(e for e in region["extents"] if e["state"] == "x1")
    assert 0.9 < x1["max_abs"] <= 1 + 1e-9


def test_discrete_model_and_theorem_4():
    T = 0.05
    A = np.array([np.eye(2) + T * np.array(a) for a in ([[0, 1], [-2, -1]], [[0, 1], [1, -1]])])
    model = tsfc.TSModel(A=A, B=[[0], [T]], premises={"x1": (-1, 1)}, period=T)
    assert model.time == "discrete" and model.period == T
    d = tsfc.klug_pdlf(model, lambda_=0.99)
    assert d.verified and d.K.shape == (2, 1, 2)


def test_bad_settings_and_shapes_are_named():
    model = benchmark(5, 500)
    with pytest.raises(tsfc.SpecError) as e:
        tsfc.tanaka_wang(model, colour="red")
    assert "colour" in str(e.value)
    with pytest.raises(tsfc.UsageError, match="B: shape"):
        tsfc.TSModel(A=np.zeros((2, 2, 2)), B=np.zeros((3, 2, 1)))
    with pytest.raises(tsfc.UsageError, match="2\\*\\*1 = 2"):
        tsfc.TSModel(A=np.zeros((3, 2, 2)), B=np.zeros((2, 1)), premises={"x1": (0, 1)})
    with pytest.raises(tsfc.SpecError, match="finite|nan|NaN"):
        tsfc.tanaka_wang(model, alpha=float("nan"))
