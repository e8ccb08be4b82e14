"""Results of ``synth``: one :class:`DesignResult` per design, numpy arrays in, the CLI's
results file out (``Results.to_json()`` is the text ``tsfc synth -o`` writes)."""
from __future__ import annotations

import enum
import json
import os
import tempfile
from typing import TYPE_CHECKING, Any, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from . import _tsfc
from ._errors import UsageError, native

if TYPE_CHECKING:
    from ._spec import Spec


class Verdict(str, enum.Enum):
    """A design's outcome, decided by the independent verification (a ``str``: it compares
    equal to the results file's strings, ``Verdict.FEASIBLE == "feasible"``)."""

    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    NOT_VERIFIED = "not-verified"
    INCONCLUSIVE = "inconclusive"

    def __str__(self) -> str:
        return self.value


class DesignResult:
    """One design's outcome. The verdict is decided by tsfc's independent verification, not
    by the solver; an infeasible design is a verdict (``verdict == "infeasible"``), not an
    exception.

    Attributes:
        name, subsystem, theorem: which design.
        verdict: ``"feasible"`` (verified), ``"infeasible"``, ``"not-verified"`` or
            ``"inconclusive"``.
        verified: the verdict is ``"feasible"`` and the independent check passed.
        time, period: ``"continuous"`` or ``"discrete"`` and the period (s).
        states, inputs: the design model's signal names.
        K: the gains, shape ``(rules, m, n)``, for ``u = -sum_i h_i K_i x`` (``None`` without
            a design).
        A, B: the vertex matrices the design was made for.
        c: the constant terms ``c_i`` of the design model, shape ``(rules, n)``, or ``None``
            when the model has none; ``equilibrium_input``: per rule, the input that holds
            the plant at ``x = 0`` against it, shape ``(rules, m)``, or ``None``.
        lyapunov: certificate matrices by name (e.g. ``"X"``, ``"P"``, ``"Q_1"``).
        certified_region: where the verdict holds (level set, binding constraint, scope,
            assumptions on external signals), or ``None``.
        infeasibility: the check of an infeasibility claim's Farkas certificate
            (``{"outcome": "certified", "radius": ..., ...}``: no solution of the SDP shorter
            than ``radius``, ``None`` meaning none at all; or ``{"outcome": "not-certified",
            "reason": ...}``), ``None`` when the solver claimed no infeasibility.
        optimality: how close a verified design's objective is to the optimum of its SDP
            (``{"minimized": "t", "objective": ..., "lower_bound": ..., "radius": ...,
            "relative_gap": ...}``: no solution with norm up to ``radius`` does better than
            ``lower_bound``; the solver's dual point checked by tsfc), or ``None``.
        local_poles: per rule, the poles of ``A_i - B_i K_i``.
        solver: the solver's name, status, iterations and time.
        raw: the design's entry of the results file.
    """

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.raw = raw
        self.name: str = raw["name"]
        self.subsystem: str = raw["subsystem"]
        self.theorem: str = raw["theorem"]
        self.verdict: Verdict = Verdict(raw["verdict"])
        self.feasible: bool = raw["feasible"]
        verification = raw.get("verification") or {}
        self.verified: bool = self.verdict == "feasible" and bool(verification.get("passed"))
        self.time: str = raw["time"]
        self.period: Optional[float] = raw.get("period")
        self.states: Tuple[str, ...] = tuple(raw["states"])
        self.inputs: Tuple[str, ...] = tuple(raw["inputs"])
        n, m, rules = len(self.states), len(self.inputs), raw["rules"]
        self.A = np.array([r["A"] for r in rules], dtype=float).reshape(len(rules), n, n)
        self.B = np.array([r["B"] for r in rules], dtype=float).reshape(len(rules), n, m)
        self.c: Optional[np.ndarray] = (
            np.array([r["c"] for r in rules], dtype=float).reshape(len(rules), n)
            if rules and all(r.get("c") is not None for r in rules)
            else None
        )
        eq = raw["model"].get("equilibrium_input")
        self.equilibrium_input: Optional[np.ndarray] = (
            None if eq is None else np.array(eq, dtype=float).reshape(len(rules), m)
        )
        gains = [r.get("K") for r in rules]
        self.K: Optional[np.ndarray] = (
            np.array(gains, dtype=float).reshape(len(rules), m, n)
            if gains and all(k is not None for k in gains)
            else None
        )
        self.lyapunov: Dict[str, np.ndarray] = {
            k: np.array(v, dtype=float) for k, v in (raw.get("lyapunov") or {}).items()
        }
        self.certified_region: Optional[Dict[str, Any]] = raw.get("certified_region")
        self.infeasibility: Optional[Dict[str, Any]] = raw.get("infeasibility")
        self.optimality: Optional[Dict[str, Any]] = raw.get("optimality")
        self.local_poles: List[np.ndarray] = [
            _poles(p) for p in verification.get("local_poles", [])
        ]
        self.solver: Dict[str, Any] = raw["solver"]
        self.warnings: List[str] = list(raw.get("warnings", []))

    def __repr__(self) -> str:
        return (
            f"DesignResult({self.name!r}, theorem={self.theorem!r}, verdict={self.verdict.value!r}, "
            f"rules={self.A.shape[0]})"
        )


def _poles(loop: Dict[str, Any]) -> np.ndarray:
    """A loop's poles as complex numbers (tsfc writes ``[re, im]`` pairs)."""
    return np.array([complex(re, im) for re, im in loop["poles"]], dtype=complex)


class Results:
    """The results of one ``synth`` call: a results file, in memory.

    Index it by design name (``res["attitude_tw"]``), iterate over its designs, save it with
    :meth:`save` (the same file ``tsfc synth -o`` writes), re-verify it with :meth:`verify`,
    or generate controllers with :meth:`codegen`.
    """

    def __init__(self, text: str, name: str = "<results>") -> None:
        self._text = text
        self._name = name
        self.raw: Dict[str, Any] = json.loads(text)
        self.designs: Dict[str, DesignResult] = {
            d["name"]: DesignResult(d) for d in self.raw["designs"]
        }

    def to_json(self) -> str:
        """The results file's text, exactly as tsfc wrote it."""
        return self._text

    def save(self, path: "os.PathLike[str] | str") -> None:
        """Writes the results file atomically (a temporary file renamed into place)."""
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(prefix=".tsfc-", dir=folder)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(self._text)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def verify(self, spec: Optional[Spec] = None) -> List[Dict[str, Any]]:
        """Re-verifies every design that claims to be verified from its own matrices,
        independently of how it was produced (``tsfc verify``); each entry's ``passed`` says.
        With ``spec``, each entry's ``spec_match`` also says whether the file's plant and
        settings are those the spec states (``tsfc verify --spec``): its ``passed`` and
        ``differences``."""
        native_spec = spec._native if spec is not None else None
        return json.loads(native(_tsfc.verify, self._text, self._name, native_spec))

    def codegen(
        self,
        designs: Sequence[str] = (),
        *,
        lang: str = "c",
        period: Optional[float] = None,
        spec: Optional[Spec] = None,
    ) -> Dict[str, str]:
        """Embeddable controllers (``tsfc codegen``) for the named verified designs (all
        when empty): file name to file text. The file is re-verified first; with ``spec``, a
        design whose plant or settings are not those the spec states is refused too
        (``tsfc codegen --spec``, :class:`RefusedError`)."""
        native_spec = spec._native if spec is not None else None
        files = native(
            _tsfc.codegen, self._text, self._name, list(designs), lang, period, native_spec
        )
        return dict(files)

    def __getitem__(self, name: str) -> DesignResult:
        try:
            return self.designs[name]
        except KeyError:
            raise UsageError(
                f"no design '{name}' in these results (designs: {', '.join(self.designs)})"
            ) from None

    def __iter__(self) -> Iterator[DesignResult]:
        return iter(self.designs.values())

    def __len__(self) -> int:
        return len(self.designs)

    def __repr__(self) -> str:
        verdicts = ", ".join(f"{d.name}: {d.verdict}" for d in self)
        return f"Results({verdicts})"


def read_results(path: "os.PathLike[str] | str") -> Results:
    """Reads a results file written by ``tsfc synth`` (or :meth:`Results.save`), with its
    schema version, every matrix's shape and every number checked.

    Raises:
        ResultsError: the file is not a valid tsfc results file.
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        from ._errors import ReadError

        raise ReadError(f"{path}: cannot read the results file: {e}", path) from None
    native(_tsfc.check_results, text, path)
    return Results(text, path)
