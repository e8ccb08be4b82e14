"""Closed-loop simulation of a scenario: numpy time series and the run metrics."""
from __future__ import annotations

import json
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np

from ._errors import UsageError, native
from ._spec import Spec


class Run:
    """One run of a scenario.

    Attributes:
        label: the run's label; designs: the designs it flies.
        t: output times (s), shape ``(N,)``.
        columns: names of the columns of ``data`` (``t``, states, references, ``cmd.<u>``
            commanded inputs, applied inputs, premises, memberships, flags).
        data: every column, shape ``(N, len(columns))``.
        diverged_at: first time a state exceeded the divergence limit, or ``None``.
        passed: every requirement of the scenario was met (``requirements`` says which).
        metrics: step responses, IAE, peaks, saturation.
        integration: which integrator ran and what it did.
        raw: the run's entry of ``summary.json``.
    """

    def __init__(self, raw: Dict[str, Any], columns: Sequence[str], data: np.ndarray) -> None:
        self.raw = raw
        self.label: str = raw["label"]
        self.designs: Tuple[str, ...] = tuple(raw["designs"])
        self.columns: Tuple[str, ...] = tuple(columns)
        self.data = data
        self.t = data[:, 0] if data.shape[1] else np.zeros(0)
        self.diverged_at: Optional[float] = raw["diverged_at"]
        self.requirements: List[Dict[str, Any]] = raw["requirements"]
        self.passed: bool = self.diverged_at is None and all(r["passed"] for r in self.requirements)
        self.metrics: Dict[str, Any] = raw["metrics"]
        self.integration: Dict[str, Any] = raw["integration"]

    def __getitem__(self, column: str) -> np.ndarray:
        """One column by name, shape ``(N,)`` (e.g. ``run["phi"]``, ``run["cmd.U1"]``)."""
        try:
            return self.data[:, self.columns.index(column)]
        except ValueError:
            raise UsageError(
                f"run '{self.label}' has no column '{column}' (columns: {', '.join(self.columns)})"
            ) from None

    def __repr__(self) -> str:
        status = f"diverged at {self.diverged_at} s" if self.diverged_at is not None else (
            "passed" if self.passed else "missed a requirement"
        )
        return f"Run({self.label!r}, rows={self.data.shape[0]}, {status})"


class Simulation:
    """A simulated scenario: its runs by label (``sim["pdlf"]``) and the report."""

    def __init__(self, report: Dict[str, Any], series: List[Tuple[List[str], bytes]]) -> None:
        self.raw = report
        self.scenario: str = report["scenario"]
        self.plant: str = report["plant"]
        self.duration: float = report["duration"]
        self.states: Tuple[str, ...] = tuple(report["states"])
        self.references: Tuple[str, ...] = tuple(report["references"])
        self.input_limits: Dict[str, List[float]] = dict(report["input_limits"])
        self.runs: Dict[str, Run] = {}
        for raw, (columns, data) in zip(report["runs"], series):
            rows = np.frombuffer(data, dtype="<f8").reshape(-1, len(columns)).copy()
            self.runs[raw["label"]] = Run(raw, columns, rows)

    @property
    def passed(self) -> bool:
        """Every run stayed bounded and met every requirement (``tsfc simulate`` exit 0)."""
        return all(r.passed for r in self.runs.values())

    def __getitem__(self, label: str) -> Run:
        try:
            return self.runs[label]
        except KeyError:
            raise UsageError(f"no run '{label}' (runs: {', '.join(self.runs)})") from None

    def __iter__(self) -> Iterator[Run]:
        return iter(self.runs.values())

    def __len__(self) -> int:
        return len(self.runs)

    def __repr__(self) -> str:
        return f"Simulation({self.scenario!r}, runs={list(self.runs.values())})"


def simulate(
    spec: Spec,
    scenario: Optional[str] = None,
    *,
    run: Union[str, Sequence[str], None] = None,
    integrator: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    max_rows: Optional[float] = None,
    max_steps: Optional[float] = None,
) -> Simulation:
    """Simulates a scenario of the spec on its plant (``tsfc simulate``); the designs the
    runs fly are synthesized and verified first.

    Args:
        spec: the spec.
        scenario: its name (optional when the spec has one scenario).
        run: a run label or a list of them (default: every run).
        integrator: ``"auto"``, ``"rk4"``, ``"tsit45"`` or ``"esdirk34"`` (default: the
            scenario's); rtol, atol: its tolerances.
        max_rows, max_steps: work caps (default 1e6 rows, 1e8 steps).

    Returns:
        the runs' time series and metrics. A diverged run or a missed requirement is in
        ``Run.passed``, not an exception.

    Raises:
        UsageError: an unknown scenario or run; RefusedError: a design did not verify;
        IntegrationError: the integrator failed (a numerical failure, not divergence).
    """
    runs = [run] if isinstance(run, str) else list(run or [])
    report, series = native(
        spec._native.simulate, scenario, runs, integrator, rtol, atol, max_rows, max_steps
    )
    return Simulation(json.loads(report), series)
