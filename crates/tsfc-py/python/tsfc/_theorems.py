"""Synthesis: a spec's designs, or one theorem applied to a model as a function call."""
from __future__ import annotations

import json
import math
from typing import Any, Dict, Optional, Sequence

from ._errors import UsageError, native
from ._model import Model
from ._results import DesignResult, Results
from ._spec import Spec, loads


def synth(spec: Spec, designs: Optional[Sequence[str]] = None, *, cross_loops: str = "summary",
          max_rules: Optional[int] = None) -> Results:
    """Synthesizes the named designs (all when ``None``) and verifies each answer
    independently of the solver (``tsfc synth``). Long solves release the GIL.

    Args:
        cross_loops: ``"summary"`` (the largest real part and modulus of the cross loops
            A_i − B_i K_j and the least stable one) or ``"full"`` (also every loop's poles),
            as ``synth --cross-loops``.
        max_rules: the rule cap of a designed subsystem (default 256), as ``--max-rules``.

    Returns:
        the results; ``Results.to_json()`` is the results file ``tsfc synth -o`` writes.
        Infeasible or unverified designs are verdicts, not exceptions.
    """
    names = [designs] if isinstance(designs, str) else list(designs or [])
    if cross_loops not in ("summary", "full"):
        raise UsageError(f"cross_loops: expected 'summary' or 'full', got {cross_loops!r}")
    if max_rules is not None and (isinstance(max_rules, bool) or not isinstance(max_rules, int) or max_rules < 1):
        raise UsageError(f"max_rules: expected an integer >= 1, got {max_rules!r}")
    full = cross_loops == "full"
    return Results(native(spec._native.synth, names, full, max_rules), spec.file)


def design(model: Model, theorem: str, **settings: Any) -> DesignResult:
    """One design of ``theorem`` on ``model`` with the spec's design settings as keyword
    arguments (``lambda_`` for the spec's ``lambda``); the settings are checked as in a spec
    file, so an unknown or invalid one is a :class:`SpecError` naming its key."""
    spec = model.spec
    name = _free_name(spec, f"{model.subsystem}_{theorem.replace('-', '_')}")
    table = {"subsystem": model.subsystem, "theorem": theorem}
    table.update({k.rstrip("_"): v for k, v in settings.items() if v is not None})
    text = spec.source + f"\n[designs.{name}]\n" + "".join(
        f"{k} = {_toml(v)}\n" for k, v in table.items()
    )
    return synth(loads(text, spec.file), [name])[name]


def tanaka_wang(model: Model, *, relaxation: Optional[str] = None, alpha: Optional[float] = None,
                **constraints: Any) -> DesignResult:
    """Theorem 1 (theory §4): a common quadratic Lyapunov function for the PDC loop.

    Args:
        relaxation: ``"tanaka-wang"`` (default) or ``"tuan"``.
        alpha: guaranteed decay rate (V' <= -2 alpha V).
        **constraints: ``input_bounds``, ``feedforward``, ``box``, ``steps``,
            ``maximize_step``, ``decay_search`` (theory §10), as in the spec.
    """
    return design(model, "tanaka-wang", relaxation=relaxation, alpha=alpha, **constraints)


def d_region(model: Model, *, center: float, radius: float, alpha: Optional[float] = None,
             **constraints: Any) -> DesignResult:
    """Theorem 3 (theory §5): Theorem 1 with every local pole in the disk
    ``|s - center| < radius``."""
    return design(model, "d-region", center=center, radius=radius, alpha=alpha, **constraints)


def klug_pdlf(model: Model, *, alpha: Optional[float] = None, lambda_: Optional[float] = None,
              decay_search: Optional[bool] = None, common_q: Optional[bool] = None,
              relaxation: Optional[str] = None, **constraints: Any) -> DesignResult:
    """Theorem 4 (theory §6, discrete models): a piecewise (parameter-dependent) Lyapunov
    function with decay ``lambda_`` (or ``alpha``: ``lambda = exp(-2 alpha T)``)."""
    return design(model, "klug-pdlf", alpha=alpha, lambda_=lambda_, decay_search=decay_search,
                  common_q=common_q, relaxation=relaxation, **constraints)


def feng_mpc(model: Model, *, x0: Sequence[float], Q: Any, R: Any, **settings: Any) -> DesignResult:
    """Theorem 5 offline (theory §7, discrete models): the MPC gains for the design state
    ``x0`` with weights ``Q``, ``R`` (``feedforward``, ``input_bounds``, ``output_bounds``,
    ``box`` as in the spec)."""
    return design(model, "feng-mpc", x0=x0, Q=Q, R=R, **settings)


def _free_name(spec: Spec, base: str) -> str:
    name, k = base, 2
    while name in spec.designs:
        name, k = f"{base}_{k}", k + 1
    return name


def _toml(value: Any) -> str:
    """A TOML value: JSON's numbers, strings, booleans and arrays are TOML's; tables inline."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {_toml(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return json.dumps(value)
