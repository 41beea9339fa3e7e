"""The dray error hierarchy.

Every error a user can cause carries a message that names the bad value, the
valid range or options, and (where there is one) the fix.  The CLI prints the
message on one line and exits non-zero; it never shows a traceback for these.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class DrayError(Exception):
    """Base class of all errors dray raises on purpose."""

    exit_code = 1


class DrayUsageError(DrayError):
    """A bad command-line value or option combination (exit code 2)."""

    exit_code = 2


class ParameterError(DrayError):
    """A parameter file or parameter value is invalid."""


class RouteError(DrayError):
    """A route or drive cycle cannot be read or is physically impossible."""


class ScenarioError(DrayError):
    """Payload, state of charge, weather or another scenario input is out of range."""


class SimulationError(DrayError):
    """The simulator reached a state it cannot continue from."""


class DrayWarning(UserWarning):
    """Warnings dray emits about its inputs (smoothing spikes, assumed defaults)."""


def did_you_mean(name: str, options: Iterable[str]) -> str:
    """Return a ' (did you mean 'x'?)' hint, or '' when nothing is close."""
    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def check_range(name: str, value: float, low: float, high: float, unit: str = "",
                error: type[DrayError] = ScenarioError) -> float:
    """Raise ``error`` unless ``low <= value <= high`` (and value is finite)."""
    import math

    u = f" {unit}" if unit else ""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise error(f"{name} = {value!r} is not a number") from None
    if not math.isfinite(x) or not (low <= x <= high):
        raise error(f"{name} = {x:g}{u} is outside the valid range {low:g}..{high:g}{u}")
    return x


def check_choice(name: str, value: str, options: Iterable[str],
                 error: type[DrayError] = ScenarioError) -> str:
    opts = list(options)
    if value not in opts:
        raise error(f"unknown {name} '{value}'{did_you_mean(str(value), opts)}; "
                    f"valid: {', '.join(opts)}")
    return value
