"""P+V gains from time-domain specifications, the paper's way, checked against ``control.step_info``.

The P+V law ``tau = KP*(theta_d - theta) - KV*omega`` on the double integrator ``I*theta'' = tau`` gives the
closed loop ``KP / (I*s**2 + KV*s + KP)`` (the paper's eq. 2), a standard second-order system with

    omega_n = sqrt(KP / I),    xi = KV / (2 * I * omega_n).

The paper picks the natural frequency from a damping ratio and a settling time by the envelope rule
``ts = R / (xi * omega_n)`` with ``R = 4.6``, and quotes the rise time ``tr = 1.8 / omega_n``. Both are
rules of thumb. Textbooks (Franklin, Powell & Emami-Naeini, *Feedback Control of Dynamic Systems*, sec. 3.4)
tie ``R = 4.6`` to a 1 % band and ``R = 4.0`` to a 2 % band, while the paper calls 4.6 its 2 % rule. ctrlkit
keeps the paper's default, makes ``R`` a parameter, and reports next to the formula the settling time that
``control.step_info`` measures on the actual closed loop, so the difference is visible.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ctrlkit import _validation as v

# python-control is imported where it is used: it takes about a second to import (it brings scipy.signal
# and matplotlib), and the simulation path never needs it.
if TYPE_CHECKING:
    import control as ct

__all__ = [
    "PVDesign",
    "SecondOrderSpec",
    "StepInfo",
    "design_pv",
    "pv_closed_loop",
    "spec_from_gains",
]

#: The paper's rule ``ts = 4.6 / (xi * omega_n)`` (its "2 %" rule; textbooks say 1 %).
PAPER_SETTLING_RULE = 4.6
#: The rise-time rule of thumb ``tr = 1.8 / omega_n`` used by the paper.
RISE_TIME_RULE = 1.8


def _damping_ratio(name: str, value: float) -> float:
    xi = v.positive(name, value)
    if xi >= 1:
        raise ValueError(
            f"{name} must lie in (0, 1) for the settling-time envelope rule ts = R/(xi*omega_n) and the "
            f"overshoot formula to hold (an underdamped loop), got {value!r}"
        )
    return xi


@dataclass(frozen=True, kw_only=True)
class SecondOrderSpec:
    """A time-domain specification for the P+V loop on ``inertia * theta'' = tau``.

    Parameters
    ----------
    damping_ratio : float
        Damping ratio ``xi`` of the closed loop, in (0, 1).
    settling_time : float
        Settling time ``ts`` in seconds, > 0, read through ``settling_rule``.
    settling_rule : float, default 4.6
        The constant ``R`` of ``ts = R / (xi * omega_n)``. The paper uses 4.6 and calls it a 2 % rule;
        textbooks give 4.0 for a 2 % band and 4.6 for 1 %.
    inertia : float, default 1.0
        Nominal inertia ``I`` the gains are designed for, > 0.

    Examples
    --------
    >>> spec = SecondOrderSpec(damping_ratio=0.7, settling_time=0.6)
    >>> round(spec.natural_frequency, 4)
    10.9524
    """

    damping_ratio: float
    settling_time: float
    settling_rule: float = PAPER_SETTLING_RULE
    inertia: float = 1.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "damping_ratio", _damping_ratio("damping_ratio", self.damping_ratio))
        set_(self, "settling_time", v.positive("settling_time", self.settling_time))
        set_(self, "settling_rule", v.positive("settling_rule", self.settling_rule))
        set_(self, "inertia", v.positive("inertia", self.inertia))
        decay = self.damping_ratio * self.settling_time
        if decay == 0 or not math.isfinite(self.settling_rule / decay):
            raise ValueError(
                f"damping_ratio={self.damping_ratio!r} with settling_time={self.settling_time!r} give no "
                "finite natural frequency; choose values nearer 1"
            )
        wn = self.natural_frequency
        gains = (wn * wn * self.inertia, 2 * self.damping_ratio * wn * self.inertia)
        if not all(math.isfinite(g) and g > 0 for g in gains):
            raise ValueError(
                f"settling_time={self.settling_time!r} with damping_ratio={self.damping_ratio!r} and "
                f"inertia={self.inertia!r} asks for gains that overflow or underflow a float"
            )

    @property
    def natural_frequency(self) -> float:
        """``omega_n = R / (xi * ts)`` in rad/s."""
        return self.settling_rule / (self.damping_ratio * self.settling_time)

    @classmethod
    def from_overshoot(
        cls,
        overshoot: float,
        *,
        settling_time: float | None = None,
        rise_time: float | None = None,
        settling_rule: float = PAPER_SETTLING_RULE,
        inertia: float = 1.0,
    ) -> SecondOrderSpec:
        """Build a spec from a percent overshoot and either a settling time or a rise time.

        Uses the exact second-order relation ``Mp = exp(-pi*xi / sqrt(1 - xi**2))``, inverted as
        ``xi = -ln(Mp) / sqrt(pi**2 + ln(Mp)**2)`` with ``Mp = overshoot / 100``.

        Examples
        --------
        >>> spec = SecondOrderSpec.from_overshoot(4.6, settling_time=0.6)
        >>> round(spec.damping_ratio, 3)
        0.7
        """
        po = v.finite("overshoot", overshoot)
        if not 0 < po < 100:
            raise ValueError(
                f"overshoot must be a percentage in (0, 100) for an underdamped loop, got {overshoot!r}"
            )
        log_mp = math.log(po / 100)
        xi = -log_mp / math.sqrt(math.pi**2 + log_mp**2)
        return cls._with_time(xi, settling_time, rise_time, settling_rule, inertia)

    @classmethod
    def from_rise_time(
        cls,
        rise_time: float,
        *,
        damping_ratio: float,
        settling_rule: float = PAPER_SETTLING_RULE,
        inertia: float = 1.0,
    ) -> SecondOrderSpec:
        """Build a spec from a damping ratio and a rise time ``tr = 1.8 / omega_n``.

        Examples
        --------
        >>> spec = SecondOrderSpec.from_rise_time(0.16435, damping_ratio=0.7)
        >>> round(spec.settling_time, 3)
        0.6
        """
        return cls._with_time(damping_ratio, None, rise_time, settling_rule, inertia)

    @classmethod
    def _with_time(cls, xi, settling_time, rise_time, settling_rule, inertia) -> SecondOrderSpec:
        if (settling_time is None) == (rise_time is None):
            raise TypeError("give exactly one of settling_time and rise_time")
        if rise_time is not None:
            xi = _damping_ratio("damping_ratio", xi)
            rule = v.positive("settling_rule", settling_rule)
            omega_n = RISE_TIME_RULE / v.positive("rise_time", rise_time)
            if xi * omega_n == 0 or not math.isfinite(rule / (xi * omega_n)):
                raise ValueError(
                    f"rise_time={rise_time!r} with damping ratio {xi!r} gives no finite settling time"
                )
            settling_time = rule / (xi * omega_n)
        return cls(
            damping_ratio=xi,
            settling_time=settling_time,
            settling_rule=settling_rule,
            inertia=inertia,
        )


@dataclass(frozen=True, kw_only=True)
class StepInfo:
    """Step-response characteristics measured by ``control.step_info`` on the closed loop.

    Times are in seconds, ``overshoot`` in percent, ``settling_band`` a fraction (0.02 is 2 %).
    ``resolution`` is the spacing of the time grid the response was sampled on: each measured time is
    exact to within it.
    """

    rise_time: float
    settling_time: float
    overshoot: float
    peak: float
    peak_time: float
    settling_band: float
    resolution: float

    def to_dict(self) -> dict[str, float]:
        """The measured values as plain floats."""
        return {
            "rise_time": self.rise_time,
            "settling_time": self.settling_time,
            "overshoot": self.overshoot,
            "peak": self.peak,
            "peak_time": self.peak_time,
            "settling_band": self.settling_band,
        }


def pv_closed_loop(kp: float, kv: float, inertia: float = 1.0) -> ct.TransferFunction:
    """The P+V loop ``KP / (I*s**2 + KV*s + KP)`` from theta_d to theta, built with ``control.feedback``.

    Its input is named ``theta_d`` and its output ``theta``, so it connects by name to the patching filters
    (whose output is ``theta_d``) in ``control.interconnect``.

    The velocity loop closes first, ``1/(I*s**2)`` with feedback ``KV*s``, then the position loop with
    unit feedback around ``KP`` times it: the block diagram of the paper's Figure A8.

    Examples
    --------
    >>> loop = pv_closed_loop(120.0, 15.0)
    >>> print(loop.num[0][0], loop.den[0][0])
    [120.] [  1.  15. 120.]
    >>> loop.input_labels, loop.output_labels
    (['theta_d'], ['theta'])
    """
    import control as ct

    kp = v.positive("kp", kp)
    kv = v.nonnegative("kv", kv)
    inertia = v.positive("inertia", inertia)
    s = ct.tf("s")
    velocity_loop = ct.feedback(1 / (inertia * s**2), kv * s)
    loop = ct.minreal(ct.feedback(kp * velocity_loop, 1), verbose=False)
    # named signals, like the filters' (tau -> theta_d): control.interconnect can connect them by name
    return ct.tf(loop.num, loop.den, inputs="theta_d", outputs="theta", name="pv_loop")


@dataclass(frozen=True, kw_only=True)
class PVDesign:
    """P+V gains designed from a :class:`SecondOrderSpec`; see :func:`design_pv`."""

    kp: float
    kv: float
    natural_frequency: float
    damping_ratio: float
    rise_time: float
    settling_time: float
    settling_rule: float
    inertia: float

    @functools.cached_property
    def closed_loop(self) -> ct.TransferFunction:
        """The closed loop ``KP/(I*s**2 + KV*s + KP)`` as a python-control ``TransferFunction``."""
        return pv_closed_loop(self.kp, self.kv, self.inertia)

    def step_info(self, settling_band: float = 0.02, points: int = 40001) -> StepInfo:
        """Measure rise time (10-90 %), settling time and overshoot with ``control.step_info``.

        Parameters
        ----------
        settling_band : float, default 0.02
            The band around the final value that counts as settled (0.02 is the 2 % band).
        points : int, default 40001
            Samples of the step response over five formula settling times; the measured times are exact
            to within the grid spacing, reported as ``resolution``.
        """
        import control as ct

        band = v.positive("settling_band", settling_band)
        n = v.integer("points", points, 100)
        horizon = 5 * max(self.settling_time, 4.0 / (self.damping_ratio * self.natural_frequency))
        timepts = np.linspace(0.0, horizon, n)
        info = ct.step_info(self.closed_loop, timepts=timepts, SettlingTimeThreshold=band)
        return StepInfo(
            rise_time=info["RiseTime"],
            settling_time=info["SettlingTime"],
            overshoot=info["Overshoot"],
            peak=info["Peak"],
            peak_time=info["PeakTime"],
            settling_band=band,
            resolution=float(timepts[1] - timepts[0]),
        )

    def to_dict(self) -> dict[str, float]:
        """The design as plain floats (no closed loop)."""
        return {
            "kp": self.kp,
            "kv": self.kv,
            "natural_frequency": self.natural_frequency,
            "damping_ratio": self.damping_ratio,
            "rise_time": self.rise_time,
            "settling_time": self.settling_time,
            "settling_rule": self.settling_rule,
            "inertia": self.inertia,
        }


def design_pv(spec: SecondOrderSpec) -> PVDesign:
    """P+V gains from a specification: ``KP = I*omega_n**2``, ``KV = 2*xi*omega_n*I`` (paper, sec. 2.1).

    Parameters
    ----------
    spec : SecondOrderSpec
        Damping ratio, settling time, settling rule and nominal inertia.

    Returns
    -------
    PVDesign
        The gains, the formula rise time ``1.8/omega_n`` and settling time, and the closed loop as a
        python-control ``TransferFunction``.

    Examples
    --------
    The paper's design (xi = 0.7, ts = 0.6):

    >>> d = design_pv(SecondOrderSpec(damping_ratio=0.7, settling_time=0.6))
    >>> round(d.kp, 2), round(d.kv, 2), round(d.rise_time, 3)
    (119.95, 15.33, 0.164)
    """
    if not isinstance(spec, SecondOrderSpec):
        raise TypeError(f"spec must be a SecondOrderSpec, got {type(spec).__name__}")
    wn = spec.natural_frequency
    try:  # the paper's formulas exactly as they were (Table 3 is reproduced bit for bit from them)
        wn2 = wn**2
    except OverflowError:
        wn2 = math.inf  # refused below
    kp = spec.inertia * wn2
    kv = 2 * spec.damping_ratio * wn * spec.inertia
    v.normal_range("design_pv", natural_frequency=wn, natural_frequency_squared=float(wn2), kp=kp, kv=kv)
    return PVDesign(
        kp=kp,
        kv=kv,
        natural_frequency=wn,
        damping_ratio=spec.damping_ratio,
        rise_time=RISE_TIME_RULE / wn,
        settling_time=spec.settling_time,
        settling_rule=spec.settling_rule,
        inertia=spec.inertia,
    )


def spec_from_gains(
    kp: float, kv: float, inertia: float = 1.0, settling_rule: float = PAPER_SETTLING_RULE
) -> SecondOrderSpec:
    """The specification a pair of P+V gains meets: the inverse of :func:`design_pv`.

    Examples
    --------
    >>> spec = spec_from_gains(119.95, 15.33)
    >>> round(spec.damping_ratio, 3), round(spec.settling_time, 3)
    (0.7, 0.6)
    """
    kp = v.positive("kp", kp)
    kv = v.positive("kv", kv)
    inertia = v.positive("inertia", inertia)
    v.normal_range("spec_from_gains", **{"kp/inertia": kp / inertia, "kv/(2*inertia)": kv / (2 * inertia)})
    wn = math.sqrt(kp / inertia)
    if not (0 < wn < math.inf) or not math.isfinite(kv / (2 * inertia * wn)):
        raise ValueError(
            f"kp={kp!r} with inertia={inertia!r} give natural frequency {wn!r}: no finite damping ratio"
        )
    xi = kv / (2 * inertia * wn)
    if xi >= 1:
        raise ValueError(
            f"kp={kp!r}, kv={kv!r} with inertia={inertia!r} give damping ratio {xi:.4g} >= 1; the "
            "underdamped spec needs kv < 2*sqrt(kp*inertia)"
        )
    rule = v.positive("settling_rule", settling_rule)
    decay = xi * wn  # = kv / (2 * inertia): the envelope's decay rate
    if not (math.isfinite(decay) and decay > 0 and math.isfinite(rule / decay)):
        raise ValueError(
            f"kp={kp!r}, kv={kv!r} with inertia={inertia!r} give an envelope decay rate {decay!r} whose "
            "settling time is not a finite number"
        )
    return SecondOrderSpec(damping_ratio=xi, settling_time=rule / decay, settling_rule=rule, inertia=inertia)
