"""TS models: the vertex matrices of a subsystem (from a spec) or given as arrays."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _tsfc
from ._errors import UsageError, native

if TYPE_CHECKING:
    from ._spec import Premise, Spec

ArrayLike = Any
PremiseArg = Union[Mapping[str, Sequence[float]], Sequence[Sequence[Any]]]


class Model:
    """The TS model of one subsystem (``tsfc model --json``), with numpy arrays.

    Attributes:
        subsystem: the subsystem's name.
        states, inputs: the design model's signal names (integral and actuator states
            included, in model order).
        premises: the premises and their boxes.
        A: vertex matrices, shape ``(rules, n, n)``.
        B: vertex matrices, shape ``(rules, n, m)``.
        corners: the premise values at each rule's corner, shape ``(rules, premises)``.
        time: ``"continuous"`` or ``"discrete"``; period: the sampling period (s) or ``None``.
        exactness: the sector model's check against the state-dependent model.
        redundant_premises: premises no vertex matrix depends on (their rules repeat).
        common_b: whether every rule has the same B.
        spec: the spec the model comes from.
        raw: the report as tsfc wrote it.
    """

    def __init__(self, report: Dict[str, Any], spec: "Spec") -> None:
        from ._spec import Premise

        self.raw = report
        self.spec = spec
        self.subsystem: str = report["subsystem"]
        self.states: Tuple[str, ...] = tuple(report["states"])
        self.inputs: Tuple[str, ...] = tuple(report["inputs"])
        self.premises: Tuple[Premise, ...] = tuple(
            Premise(p["name"], p["expr"], p["lo"], p["hi"]) for p in report["premises"]
        )
        rules = report["rules"]
        n, m = len(self.states), len(self.inputs)
        self.A = np.array([r["A"] for r in rules], dtype=float).reshape(len(rules), n, n)
        self.B = np.array([r["B"] for r in rules], dtype=float).reshape(len(rules), n, m)
        self.corners = np.array(
            [[r["corner"][p.name] for p in self.premises] for r in rules], dtype=float
        ).reshape(len(rules), len(self.premises))
        self.time: str = report["time"]
        self.period: Optional[float] = report["period"]
        self.exactness: Dict[str, Any] = report["exactness"]
        self.redundant_premises: Tuple[str, ...] = tuple(report["redundant_premises"])
        self.common_b: bool = report["common_b"]

    @property
    def rules(self) -> int:
        """The number of rules (vertex models)."""
        return self.A.shape[0]

    def memberships(self, z: ArrayLike) -> np.ndarray:
        """Rule weights ``h_i(z)`` (theory §1), each premise clamped to its box.

        Args:
            z: premise values in ``premises`` order, shape ``(p,)`` for one point or
                ``(N, p)`` for N points.

        Returns:
            shape ``(rules,)`` or ``(N, rules)``; each row sums to 1.
        """
        used = self.premises
        if not used:
            raise UsageError(
                f"subsystem '{self.subsystem}' has no premises (a model given by its vertices "
                "has no memberships)"
            )
        points = np.asarray(z, dtype=float)
        single = points.ndim == 1
        rows = np.atleast_2d(points)
        if rows.ndim != 2 or rows.shape[1] != len(used):
            raise UsageError(
                f"z: shape {points.shape}, expected ({len(used)},) or (N, {len(used)}): "
                f"one value per premise ({', '.join(p.name for p in used)})"
            )
        bounds = [(p.lo, p.hi) for p in used]
        h = np.array(native(_tsfc.memberships, bounds, rows.tolist()), dtype=float)
        return h[0] if single else h

    def controllability(self) -> Dict[str, Any]:
        """Rank and PBH test of every vertex; ``["all_controllable"]`` is the verdict."""
        return self.spec.controllability(self.subsystem)[0]

    def __repr__(self) -> str:
        return (
            f"Model({self.subsystem!r}, rules={self.rules}, states={list(self.states)}, "
            f"inputs={list(self.inputs)}, time={self.time!r})"
        )


class TSModel(Model):
    """A TS model given by its vertex matrices, without a TOML spec.

    Args:
        A: vertex matrices, shape ``(rules, n, n)`` (a single ``(n, n)`` is one rule).
        B: vertex matrices, shape ``(rules, n, m)`` or one ``(n, m)`` shared by every rule.
        premises: ``None`` for a model known only by its vertices (enough for the LMI
            conditions), or the premises and boxes, ``{"z1": (lo, hi), ...}`` or
            ``[("z1", lo, hi), ...]`` (``("z1", "expr", lo, hi)`` to give an expression of the
            states): then ``rules = 2**p`` in tsfc's order (first premise varies slowest,
            upper bound first), and the model has memberships.
        states, inputs: signal names (default ``x1..xn``, ``u1..um``).
        period: ``None`` for continuous time, or the sampling period (s) of a model already
            written in discrete form.
        name: the subsystem's name.

    Example:
        >>> m = tsfc.TSModel(A=[[[0, 1], [-1, -1]], [[0, 1], [1, -1]]], B=[[0], [1]],
        ...                  premises={"x1": (-1, 1)})
        >>> tsfc.tanaka_wang(m).verdict
        'feasible'
    """

    def __init__(
        self,
        A: ArrayLike,
        B: ArrayLike,
        *,
        premises: Optional[PremiseArg] = None,
        states: Optional[Sequence[str]] = None,
        inputs: Optional[Sequence[str]] = None,
        period: Optional[float] = None,
        name: str = "model",
    ) -> None:
        from ._spec import from_dict

        a, b = _vertex_arrays(A, B)
        rules, n, m = a.shape[0], a.shape[1], b.shape[2]
        states = list(states) if states is not None else [f"x{i + 1}" for i in range(n)]
        inputs = list(inputs) if inputs is not None else [f"u{i + 1}" for i in range(m)]
        _check_names("states", states, n)
        _check_names("inputs", inputs, m)
        subsystem: Dict[str, Any] = {"states": states, "inputs": inputs}
        if period is not None:
            subsystem.update(time="discrete", period=period)
        external: List[str] = []
        if premises is None:
            subsystem["vertices"] = [{"A": a[i], "B": b[i]} for i in range(rules)]
        else:
            table = _premise_table(premises)
            if rules != 2 ** len(table):
                raise UsageError(
                    f"A: {rules} vertex matrices for {len(table)} premises, expected "
                    f"2**{len(table)} = {2 ** len(table)} (one per corner of the premise box)"
                )
            subsystem["premises"] = table
            subsystem["A"] = _blend(a, table)
            subsystem["B"] = _blend(b, table)
            signals = [p.get("expr", p["name"]) for p in table]
            external = [s for s in signals if s.isidentifier() and s not in states]
        spec = from_dict(
            {
                "spec": {"name": name},
                "signals": {"states": states, "inputs": inputs, "external": external},
                "subsystems": {name: subsystem},
            },
            name=f"<TSModel {name}>",
        )
        super().__init__(spec.models()[name].raw, spec)


def _vertex_arrays(A: ArrayLike, B: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """``A`` as ``(rules, n, n)`` and ``B`` as ``(rules, n, m)``, dimensions checked."""
    a = np.asarray(A, dtype=float)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3 or a.shape[1] != a.shape[2] or a.shape[0] == 0:
        raise UsageError(f"A: shape {np.shape(A)}, expected (rules, n, n) or (n, n)")
    b = np.asarray(B, dtype=float)
    if b.ndim == 2:
        b = np.broadcast_to(b, (a.shape[0],) + b.shape)
    if b.ndim != 3 or b.shape[0] != a.shape[0] or b.shape[1] != a.shape[1]:
        raise UsageError(
            f"B: shape {np.shape(B)}, expected ({a.shape[0]}, {a.shape[1]}, m) or "
            f"({a.shape[1]}, m) to match A of shape {a.shape}"
        )
    return a, b


def _check_names(what: str, names: Sequence[str], size: int) -> None:
    if len(names) != size:
        raise UsageError(f"{what}: {len(names)} names, expected {size} (the matrices' size)")


def _premise_table(premises: PremiseArg) -> List[Dict[str, Any]]:
    """The spec's premise list from a dict or a list of tuples."""
    items = list(premises.items()) if isinstance(premises, Mapping) else list(premises)
    table = []
    for item in items:
        if isinstance(premises, Mapping):
            name, bounds = item
            entry: Dict[str, Any] = {"name": name, "bounds": list(bounds)}
        elif len(item) == 3:
            entry = {"name": item[0], "bounds": [item[1], item[2]]}
        elif len(item) == 4:
            entry = {"name": item[0], "expr": item[1], "bounds": [item[2], item[3]]}
        else:
            raise UsageError(f"premises: {item!r}, expected (name, lo, hi) or (name, expr, lo, hi)")
        table.append(entry)
    return table


def _blend(m: np.ndarray, table: List[Dict[str, Any]]) -> List[List[Any]]:
    """Entries of the matrix whose sector model has exactly the vertices ``m``: the
    multilinear interpolation ``sum_i m_i prod_j w_j`` with ``w = (z - lo)/(hi - lo)`` at a
    rule's upper side and ``(hi - z)/(hi - lo)`` at its lower side (theory §1)."""
    p = len(table)
    weights = []
    for i in range(m.shape[0]):
        factors = []
        for j, entry in enumerate(table):
            lo, hi = (float(v) for v in entry["bounds"])
            z = entry["name"]
            upper = (i >> (p - 1 - j)) & 1 == 0
            factors.append(f"({z} - ({lo!r}))/({hi!r} - ({lo!r}))" if upper else f"(({hi!r}) - {z})/({hi!r} - ({lo!r}))")
        weights.append("*".join(factors))
    rows, cols = m.shape[1], m.shape[2]
    out: List[List[Any]] = []
    for r in range(rows):
        row: List[Any] = []
        for c in range(cols):
            values = m[:, r, c]
            if np.all(values == values[0]):
                row.append(float(values[0]))
            else:
                row.append(" + ".join(f"({float(v)!r})*{w}" for v, w in zip(values, weights) if v != 0) or 0.0)
        out.append(row)
    return out
