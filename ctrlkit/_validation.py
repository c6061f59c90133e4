"""Small argument checks shared by every public entry point.

Each message names the parameter, the value received, what was expected and, where there is one, the fix.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any


def finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is not a finite real number."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a finite real number, got the boolean {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return x


def positive(name: str, value: Any) -> float:
    """A finite number strictly greater than zero."""
    x = finite(name, value)
    if x <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return x


def nonnegative(name: str, value: Any) -> float:
    """A finite number greater than or equal to zero."""
    x = finite(name, value)
    if x < 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return x


def vector(name: str, value: Any, size: int, nonnegative: bool = False) -> tuple[float, ...]:
    """A sequence of ``size`` finite reals (each >= 0 with ``nonnegative``), as a tuple of floats."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise ValueError(f"{name} must be a sequence of {size} finite numbers, got {value!r}")
    items = list(value)
    if len(items) != size:
        raise ValueError(f"{name} must be a sequence of {size} finite numbers, got {value!r}")
    out = tuple(finite(name, x) + 0.0 for x in items)
    if nonnegative and any(x < 0 for x in out):
        raise ValueError(f"{name} must have every entry >= 0, got {value!r}")
    return out


def pair(name: str, value: Any, nonnegative: bool = False) -> tuple[float, float]:
    """Two finite reals, e.g. an ``(angle, rate)`` pair, as a tuple of floats."""
    return vector(name, value, 2, nonnegative)  # type: ignore[return-value]


def integer(name: str, value: Any, minimum: int) -> int:
    """An integer (not a float, not a bool) no smaller than ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def choice(name: str, value: Any, options: Iterable[str]) -> str:
    """One of a fixed set of strings."""
    options = tuple(options)
    if value not in options:
        valid = ", ".join(repr(o) for o in options)
        raise ValueError(f"{name} must be one of {valid}, got {value!r}")
    return value


def normal_range(what: str, **values: float) -> None:
    """Refuse intermediate results outside the normal float range (subnormal, zero, overflowed or NaN).

    A subnormal number keeps fewer than 16 digits, so a formula through it returns a plausible, inaccurate
    answer; the message names the quantities and says what to do.
    """
    tiny, huge = 2.2250738585072014e-308, 1.7976931348623157e308
    bad = {k: x for k, x in values.items() if not tiny <= abs(x) <= huge}
    if bad:
        shown = ", ".join(f"{k} = {x!r}" for k, x in bad.items())
        raise ValueError(
            f"{what}: {shown} is outside the range of float arithmetic (2.2e-308 to 1.8e308), where the "
            "result would lose digits silently; rescale time or inertia"
        )


#: Upper bounds that keep a run finite in time: beyond them a Monte Carlo would take hours (every plant).
MAX_TRIALS = 10**9
MAX_STEPS = 10**7


def trials(value: Any) -> int:
    """A Monte Carlo's trial count: an integer in [2, MAX_TRIALS] (a standard deviation needs two)."""
    n = integer("trials", value, 2)
    if n > MAX_TRIALS:
        raise ValueError(
            f"trials must be at most {MAX_TRIALS:.0e} (a longer run would take hours), got {value!r}"
        )
    return n


def time_grid(step: Any, horizon: float, replan_interval: Any) -> tuple[float, float | None]:
    """``(step, replan_interval)`` checked against the horizon: a step > 0 dividing it into at most
    :data:`MAX_STEPS` whole steps, and a re-plan interval (None: every step) that is a whole multiple of the
    step and at most the horizon."""
    h = positive("step", step)
    if not math.isfinite(horizon) or not math.isfinite(horizon / h):
        raise ValueError(
            f"final_time - start_time = {horizon!r} with step={step!r} is not a finite number of steps"
        )
    if horizon / h > MAX_STEPS + 0.5:
        raise ValueError(
            f"step={step!r} gives {horizon / h:.3g} steps over the horizon {horizon!r}; "
            f"at most {MAX_STEPS:.0e} are allowed: use a larger step"
        )
    n = round(horizon / h)
    if n < 1 or abs(n * h - horizon) > 1e-9 * horizon:
        best = horizon / max(n, 1)
        raise ValueError(
            f"step={step!r} does not divide the horizon {horizon!r} into whole steps; the nearest "
            f"valid step is {best!r} ({max(n, 1)} steps)"
        )
    if replan_interval is None:
        return h, None
    interval = positive("replan_interval", replan_interval)
    if interval > horizon * (1 + 1e-12):
        raise ValueError(f"replan_interval must be at most the horizon {horizon!r}, got {replan_interval!r}")
    ratio = interval / h
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ValueError(
            f"replan_interval={replan_interval!r} must be a whole multiple of "
            f"step={step!r}; the nearest is {max(1, round(ratio)) * h!r}"
        )
    return h, interval


def spread(value: Any) -> float:
    """``inertia_spread``: a fraction in [0, 1)."""
    s = finite("inertia_spread", value)
    if not 0 <= s < 1:
        raise ValueError(f"inertia_spread must lie in [0, 1), got {value!r}")
    return s
