"""tsfc: Takagi–Sugeno fuzzy controller design by LMIs, from Python.

The same library as the ``tsfc`` command line: a TOML plant spec (or vertex matrices as
numpy arrays) in; TS models, independently verified gains, certified regions, closed-loop
simulations, sampling-time sweeps and feasibility maps out, as numpy arrays and the CLI's
JSON. Long calls release the GIL and run on tsfc's own threads.

    >>> import tsfc
    >>> spec = tsfc.load("specs/quad.toml")
    >>> res = tsfc.synth(spec, designs=["attitude_tw"])
    >>> res["attitude_tw"].verdict, res["attitude_tw"].K.shape
    ('feasible', (8, 3, 6))
    >>> sim = tsfc.simulate(spec, "continuous_ideal", run="tanaka-wang")

Errors are exceptions (:class:`SpecError` with ``.file``, ``.key``, ``.line``,
``.column``); an infeasible design is a verdict (``DesignResult.verdict``), not an error.
See docs/python.md in the repository for the reference.
"""
from . import _tsfc
from ._errors import (
    IntegrationError,
    InternalError,
    ReadError,
    RefusedError,
    ResultsError,
    SpecError,
    TsfcError,
    UsageError,
    WriteError,
)
from ._model import Model, TSModel
from ._results import DesignResult, Results, Verdict, read_results
from ._simulate import Run, Simulation, simulate
from ._spec import DesignInfo, Premise, ScenarioInfo, Spec, SubsystemInfo, from_dict, load, loads
from ._studies import FeasibilityMap, Sweep, feasibility_map, sweep_ts
from ._theorems import d_region, design, feng_mpc, klug_pdlf, synth, tanaka_wang

#: ``tsfc.map`` is the CLI's name for :func:`feasibility_map`.
map = feasibility_map

__version__: str = _tsfc.version()

__all__ = [
    "DesignInfo",
    "DesignResult",
    "FeasibilityMap",
    "IntegrationError",
    "InternalError",
    "Model",
    "Premise",
    "ReadError",
    "RefusedError",
    "Results",
    "ResultsError",
    "Run",
    "ScenarioInfo",
    "Simulation",
    "Spec",
    "SpecError",
    "SubsystemInfo",
    "Sweep",
    "TSModel",
    "TsfcError",
    "UsageError",
    "Verdict",
    "WriteError",
    "d_region",
    "design",
    "feasibility_map",
    "feng_mpc",
    "from_dict",
    "klug_pdlf",
    "load",
    "loads",
    "map",
    "read_results",
    "simulate",
    "sweep_ts",
    "synth",
    "tanaka_wang",
]
