"""Specs: a TOML plant spec loaded from a file, from text, or from a dict of the same shape."""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from . import _tsfc
from ._errors import SpecError, native
from ._model import Model

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class Premise:
    """A premise ``z = expr(signals)`` and its box ``[lo, hi]``."""

    name: str
    expr: str
    lo: float
    hi: float


@dataclass(frozen=True)
class SubsystemInfo:
    """A ``[subsystems.NAME]`` table: its signals, premises and time domain."""

    name: str
    states: Tuple[str, ...]
    inputs: Tuple[str, ...]
    external: Tuple[str, ...]
    premises: Tuple[Premise, ...]
    time: str
    period: Optional[float]


@dataclass(frozen=True)
class DesignInfo:
    """A ``[designs.NAME]`` table: which theorem on which subsystem."""

    name: str
    subsystem: str
    theorem: str


@dataclass(frozen=True)
class ScenarioInfo:
    """A ``[scenarios.NAME]`` table: its duration and the labels of its runs."""

    name: str
    description: Optional[str]
    duration: float
    runs: Tuple[str, ...]


class Spec:
    """A parsed and validated plant spec (what ``tsfc synth SPEC`` reads).

    Create one with :func:`load`, :func:`loads` or :func:`from_dict`. ``subsystems``,
    ``designs`` and ``scenarios`` are ordered dicts keyed by name, as in the file.
    """

    def __init__(self, native_spec: Any) -> None:
        self._native = native_spec
        info = json.loads(native(native_spec.info))
        self.file: str = info["file"]
        self.name: str = info["name"]
        self.description: Optional[str] = info["description"]
        self.parameters: Dict[str, float] = dict(info["parameters"])
        self.states: Tuple[str, ...] = tuple(info["states"])
        self.inputs: Tuple[str, ...] = tuple(info["inputs"])
        self.external: Tuple[str, ...] = tuple(info["external"])
        self.plants: Tuple[str, ...] = tuple(info["plants"])
        self.subsystems: Dict[str, SubsystemInfo] = {
            s["name"]: SubsystemInfo(
                name=s["name"],
                states=tuple(s["states"]),
                inputs=tuple(s["inputs"]),
                external=tuple(s["external"]),
                premises=tuple(Premise(p["name"], p["expr"], *p["bounds"]) for p in s["premises"]),
                time=s["time"],
                period=s["period"],
            )
            for s in info["subsystems"]
        }
        self.designs: Dict[str, DesignInfo] = {
            d["name"]: DesignInfo(d["name"], d["subsystem"], d["theorem"]) for d in info["designs"]
        }
        self.scenarios: Dict[str, ScenarioInfo] = {
            s["name"]: ScenarioInfo(s["name"], s["description"], s["duration"], tuple(s["runs"]))
            for s in info["scenarios"]
        }

    @property
    def source(self) -> str:
        """The spec's TOML text (for a spec from a dict: the TOML tsfc wrote from it)."""
        return self._native.source

    def model(self, subsystem: str) -> Model:
        """The TS model of one subsystem: vertex matrices, premises, memberships."""
        reports = json.loads(native(self._native.models, subsystem))
        return Model(reports[0], self)

    def models(self) -> Dict[str, Model]:
        """The TS model of every subsystem, keyed by name."""
        reports = json.loads(native(self._native.models, None))
        return {r["subsystem"]: Model(r, self) for r in reports}

    def controllability(self, subsystem: Optional[str] = None) -> List[Dict[str, Any]]:
        """Rank and PBH test of every vertex (``tsfc check-controllability --json``)."""
        return json.loads(native(self._native.controllability, subsystem))

    def validate(
        self,
        subsystems: Sequence[str] = (),
        *,
        plant: Optional[str] = None,
        duration: Optional[float] = None,
        seed: Optional[int] = None,
        tolerance: Optional[float] = None,
    ) -> Dict[str, Any]:
        """The TS models against the spec's state-dependent models, and against a
        ``[plants.NAME]`` ODE when ``plant`` names one (``tsfc validate --json``).

        The report's ``subsystems[i].passed`` is the verdict; a comparison that compared
        nothing does not pass.
        """
        text = native(self._native.validate, list(subsystems), plant, duration, seed, tolerance)
        return json.loads(text)

    def __repr__(self) -> str:
        return (
            f"Spec({self.name!r}, file={self.file!r}, subsystems={list(self.subsystems)}, "
            f"designs={list(self.designs)}, scenarios={list(self.scenarios)})"
        )


def load(path: PathLike) -> Spec:
    """Reads, parses and validates a spec file.

    Raises:
        ReadError: the file cannot be read.
        SpecError: the spec is malformed or invalid; ``.key``, ``.line`` and ``.column`` say where.
    """
    return Spec(native(_tsfc.load, os.fspath(path)))


def loads(text: str, name: str = "<string>") -> Spec:
    """Parses and validates spec text; ``name`` stands for the file in messages."""
    return Spec(native(_tsfc.loads, text, name))


def from_dict(spec: Mapping[str, Any], name: str = "<dict>") -> Spec:
    """A spec from a dict with the TOML spec's structure (``{"signals": {...},
    "subsystems": {...}, "designs": {...}}``); numpy arrays are accepted for matrices.

    tsfc writes the dict as TOML and checks it like a file, so errors name the same keys.

    Raises:
        SpecError: as for a file; a NaN or infinite number is refused naming its key.
    """
    return Spec(native(_tsfc.loads_json, json.dumps(_plain(spec, name, "")), name))


def _plain(value: Any, file: str, key: str) -> Any:
    """Nested dicts, lists and numbers, from numpy arrays and scalars; ``None`` entries
    dropped; a non-finite number is a :class:`SpecError` naming its key (JSON has no NaN)."""
    if isinstance(value, Mapping):
        return {
            str(k): _plain(v, file, f"{key}.{k}" if key else str(k))
            for k, v in value.items()
            if v is not None
        }
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v, file, f"{key}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, float) and not math.isfinite(value):
        raise SpecError(f"{file}: {key}: {value} is not a finite number", file, key)
    return value
