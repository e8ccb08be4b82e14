"""Exceptions: every tsfc error as a Python exception that names its file, key and location.

An engineering answer (infeasible, not verified, unstable) is never an exception: it is a
verdict on the result object. Only what the CLI reports with exit codes 2 and 3 (bad input,
an integrator failure, an internal error) and a refusal (exit 1, e.g. simulating a design
that did not verify) raise.
"""
from __future__ import annotations

from typing import Any, Callable, Optional, TypeVar

from . import _tsfc

T = TypeVar("T")


class TsfcError(Exception):
    """Base of every tsfc exception.

    Attributes:
        message: the message the CLI would print.
        file: the spec or results file it is about (``None`` when it is about a request).
        key: the spec key path (``"subsystems.attitude.A (row 2, column 4)"``), when known.
        line, column: 1-based position of the key in the spec text, when known.
    """

    def __init__(
        self,
        message: str,
        file: Optional[str] = None,
        key: Optional[str] = None,
        line: Optional[int] = None,
        column: Optional[int] = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.key = key
        self.line = line
        self.column = column


class SpecError(TsfcError, ValueError):
    """The spec is malformed or invalid (CLI exit code 2): ``.key`` names the offending key."""


class ReadError(TsfcError, OSError):
    """An input file could not be read (CLI exit code 2)."""


class ResultsError(TsfcError, ValueError):
    """A results file is not what tsfc wrote, or fails its checks (CLI exit code 2)."""


class WriteError(TsfcError, OSError):
    """An output could not be written (CLI exit code 2)."""


class UsageError(TsfcError, ValueError):
    """A request names something the spec does not have, or an invalid option (exit code 2)."""


class RefusedError(TsfcError):
    """A negative answer that stops the call, e.g. simulating an unverified design (exit 1)."""


class IntegrationError(TsfcError, ArithmeticError):
    """The ODE integrator could not cross an interval: a numerical failure, not a verdict
    on the loop (CLI exit code 3)."""


class InternalError(TsfcError, RuntimeError):
    """A failure inside tsfc or a library it uses (CLI exit code 3)."""


_KINDS = {
    "spec": SpecError,
    "read": ReadError,
    "results": ResultsError,
    "write": WriteError,
    "usage": UsageError,
    "refused": RefusedError,
    "integration": IntegrationError,
    "internal": InternalError,
}


def native(f: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Calls a native function and re-raises its error as the typed exception."""
    try:
        return f(*args, **kwargs)
    except _tsfc.NativeError as e:
        kind, message, file, key, line, column = e.args
        raise _KINDS.get(kind, TsfcError)(message, file, key, line, column) from None
