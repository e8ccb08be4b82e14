"""Sampling-time sweeps and feasibility maps, as arrays ready for matplotlib."""
from __future__ import annotations

import json
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from ._errors import native
from ._spec import Spec


class Sweep:
    """A sampling-time sweep (``tsfc sweep-ts``): one point per (design period, actual
    period); every array has shape ``(len(design_periods), len(actual_periods))``.

    Attributes:
        design_periods, actual_periods: the grid (s).
        verdict: ``"stable"``, ``"unstable"``, ``"inconclusive"`` or ``"no-design"`` per point.
        rho_local, rho_cross: largest spectral radius of the frozen-premise local and cross
            loops (NaN where not computed).
        design_verdict: the design's verdict at each design period.
        raw: the sweep result file's content.
    """

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.raw = raw
        config = raw["config"]
        self.design: str = config["design"]
        self.design_periods = np.array(config["design_periods"], dtype=float)
        self.actual_periods = np.array(config["actual_periods"], dtype=float)
        shape = (len(self.design_periods), len(self.actual_periods))
        self.verdict = np.full(shape, "", dtype=object)
        self.design_verdict = np.full(shape, "", dtype=object)
        self.rho_local = np.full(shape, np.nan)
        self.rho_cross = np.full(shape, np.nan)
        for p in raw["points"]:
            at = divmod(p["index"], shape[1])
            self.verdict[at] = p["verdict"]
            self.design_verdict[at] = p["design_verdict"]
            self.rho_local[at] = _number(p["rho_local"])
            self.rho_cross[at] = _number(p["rho_cross"])

    def to_json(self) -> str:
        """The sweep result file's text (what ``tsfc sweep-ts -o`` writes)."""
        return json.dumps(self.raw, indent=2) + "\n"

    def __repr__(self) -> str:
        counts = {v: int((self.verdict == v).sum()) for v in np.unique(self.verdict)}
        return f"Sweep({self.design!r}, points={self.verdict.size}, verdicts={counts})"


class FeasibilityMap:
    """A feasibility map (``tsfc map``) over one or two parameters.

    Attributes:
        params: the parameters, first (rows) then second (columns).
        values: each axis's values.
        cells: per design, an array of ``"feasible"``, ``"infeasible"``, ``"inconclusive"``
            or ``"error"`` of shape ``(len(values[0]),)`` or ``(len(values[0]), len(values[1]))``.
        feasible: per design, the same shape as booleans (verified feasible).
        errors: the spec error at each point that has one, keyed by its parameter values.
        raw: the map result file's content.
    """

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.raw = raw
        config = raw["config"]
        self.params: Tuple[str, ...] = tuple(a["param"] for a in config["axes"])
        self.values: Tuple[np.ndarray, ...] = tuple(
            np.array(a["values"], dtype=float) for a in config["axes"]
        )
        self.designs: Tuple[str, ...] = tuple(config["designs"])
        shape = tuple(len(v) for v in self.values)
        self.cells: Dict[str, np.ndarray] = {
            d: np.full(shape, "", dtype=object) for d in self.designs
        }
        self.errors: Dict[Tuple[float, ...], str] = {}
        for p in raw["points"]:
            at = np.unravel_index(p["index"], shape)
            for d, cell in zip(self.designs, p["cells"]):
                self.cells[d][at] = cell
            if p.get("error"):
                self.errors[tuple(p["values"])] = p["error"]
        self.feasible: Dict[str, np.ndarray] = {
            d: self.cells[d] == "feasible" for d in self.designs
        }

    def to_json(self) -> str:
        """The map result file's text (what ``tsfc map -o`` writes)."""
        return json.dumps(self.raw, indent=2) + "\n"

    def __repr__(self) -> str:
        share = ", ".join(f"{d}: {int(f.sum())}/{f.size} feasible" for d, f in self.feasible.items())
        return f"FeasibilityMap(params={list(self.params)}, {share})"


def _number(v: Optional[float]) -> float:
    return np.nan if v is None else float(v)


def sweep_ts(
    spec: Spec,
    design: str,
    design_periods: Sequence[float],
    actual_periods: Optional[Sequence[float]] = None,
    *,
    evaluation: str = "zoh",
    actuator: bool = False,
    simulate: Optional[str] = None,
) -> Sweep:
    """Sweeps a discrete design over design periods T_d (its gains recomputed at each) and
    actual periods T_a (the gains run at), judging each point on the plant sampled at T_a
    (``tsfc sweep-ts``), in parallel on tsfc's threads.

    Args:
        evaluation: how the plant is sampled at T_a, ``"zoh"`` or ``"euler"``.
        actuator: put the subsystem's declared actuator lag in the loop.
        simulate: also simulate this scenario at every point.
    """
    text = native(
        spec._native.sweep,
        design,
        [float(t) for t in design_periods],
        None if actual_periods is None else [float(t) for t in actual_periods],
        evaluation,
        actuator,
        simulate,
    )
    return Sweep(json.loads(text))


def feasibility_map(
    spec: Spec, params: Mapping[str, Sequence[float]], designs: Sequence[str] = ()
) -> FeasibilityMap:
    """The feasibility of designs (all when empty) over one or two spec parameters
    (``tsfc map``): every grid point re-reads the spec with the parameters replaced.

    Args:
        params: ``{"a": values}`` or ``{"a": values, "b": values}`` (first axis = rows).
    """
    axes = [(name, [float(v) for v in values]) for name, values in params.items()]
    return FeasibilityMap(json.loads(native(spec._native.map, axes, list(designs))))

