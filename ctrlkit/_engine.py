"""The plant-agnostic Monte Carlo pieces (random-number blocks, chunks, :class:`Run`) and the one-axis
fixed-step RK4 batch engine with its draws.

Semantics (DESIGN.md, the contract that makes the numbers comparable with the paper's Simulink runs):

- plant ``I*theta'' = tau`` per trial, ``I ~ Uniform(I0*(1-spread), I0*(1+spread))``;
- sensors ``theta_hat = theta + n_theta``, ``omega_hat = omega + n_omega``, independent N(0, sigma^2) drawn
  once per step and held over that step's four RK4 stages;
- classic RK4 with step h on [t0, tf], ``t_k = t0 + k*h``; controls evaluated at every stage
  ("continuous") or at ``t_k`` and held ("zoh"); the cost ``J = 1/2 integral(tau^2)`` is an extra state
  integrated by the same RK4;
- what a controller computes once per sample (RTOC's re-plan) is computed at every step start, or every
  ``replan_every`` steps, and held in between.

Disturbances and biased, coloured sensors (issue 14), all off by default:

- a constant external torque ``d`` per trial, ``I*theta'' = tau + d``, ``d ~ N(disturbance_torque,
  disturbance_std^2)``, known to no controller (the cost stays ``1/2 integral(tau^2)`` of the control);
- a constant sensor bias per trial, ``(b_theta, b_omega) ~ N(sensor_bias, diag(sensor_bias_std)^2)``, added
  to the held noise (the noise array is "what the sensor adds");
- Gauss–Markov noise: the white draws ``w_k`` filtered exactly, ``x_0 = sigma w_0``, ``x_{k+1} = a x_k +
  sigma sqrt(1 - a^2) w_{k+1}``, ``a = exp(-h/tau)`` (stationary from the start; ``tau = 0`` is ``a = 0``,
  the white noise itself).

Random numbers are laid out in fixed blocks of :data:`RNG_BLOCK` trials. Block ``b`` draws from its own
stream, ``SFC64(SeedSequence(seed, spawn_key=(b,)))``: first its inertias, then its noise for every step.
The disturbances come from the child stream ``spawn_key=(b, 1)``, the biases from ``(b, 2)``, so that
turning them on changes no other draw.
Every per-trial computation is elementwise, so a trial's result depends only on the scenario and its block,
never on how blocks are grouped into chunks or spread over workers.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ctrlkit import _validation as v
from ctrlkit.controllers import PV, CLIPatch, Controller, DIPatch, DIPatchTuned, RTOCCLIPatch
from ctrlkit.scenario import Scenario

#: Trials per random-number block.
RNG_BLOCK = 1024
#: A trial whose final state lies beyond this many times the manoeuvre's own scale (see
#: :func:`divergence_scale`), or is not finite, is marked diverged; every plant uses the same factor.
DIVERGENCE_FACTOR = 1e3
#: The relative error of the fastest closed-loop eigenvalue that the integration step may introduce before
#: :class:`StepSizeWarning`: half a unit in the 4th significant digit the tables print.
EIGENVALUE_TOLERANCE = 5e-5

Array = NDArray[np.float64]


def block_sizes(trials: int) -> list[int]:
    """The sizes of the random-number blocks that ``trials`` trials fall into."""
    full, rest = divmod(trials, RNG_BLOCK)
    return [RNG_BLOCK] * full + ([rest] if rest else [])


def chunk_ranges(trials: int, chunk_blocks: int) -> list[range]:
    """Consecutive groups of ``chunk_blocks`` random-number blocks covering ``trials`` trials."""
    chunk_blocks = v.integer("chunk_blocks", chunk_blocks, 1)
    nblocks = len(block_sizes(trials))
    return [range(b, min(b + chunk_blocks, nblocks)) for b in range(0, nblocks, chunk_blocks)]


@dataclass(frozen=True)
class Draws:
    """The random inputs of a group of trials: true inertias, held sensor noise (steps, 2, trials) with
    any bias and colouring applied, and (issue 14) the per-trial disturbance torques and sensor biases."""

    inertia: Array
    noise: Array | None  # None when noise_std == 0 and the sensors are unbiased
    disturbance: Array | None = None  # (trials,), None without a disturbance
    bias: Array | None = None  # (2, trials): angle, rate; None for unbiased sensors


def block_generator(seed: int, block: int) -> np.random.Generator:
    """The random stream of random-number block ``block``: ``SFC64(SeedSequence(seed, spawn_key=(block,)))``.

    Every plant draws a block's trials from it, first the per-trial dispersions, then the sensor noise step
    by step. New random inputs come from child streams ``SeedSequence(seed, spawn_key=(block, k))``, k >= 1.
    """
    # SFC64 rather than numpy's default PCG64: the noise draw is about half of a large run, and SFC64 draws
    # normals about 20 % faster; it passes the same statistical test batteries (PractRand, BigCrush).
    return np.random.Generator(np.random.SFC64(np.random.SeedSequence(seed, spawn_key=(block,))))


@dataclass
class Run:
    """What integrating one controller over ``m`` trials produced, for any plant.

    Attributes
    ----------
    samples : ndarray, shape (m, len(plant.metrics))
        The per-trial figures of merit, columns in the plant's ``metrics`` order.
    diverged : ndarray of bool, shape (m,)
        Trials whose state left the manoeuvre's scale or stopped being finite.
    trajectories : dict of str to ndarray, or None
        Recorded signals, trials first: states ``(m, steps + 1, ...)``, inputs ``(m, steps, ...)``.
    """

    samples: Array
    diverged: NDArray[np.bool_]
    trajectories: dict[str, Array] | None = field(default=None)


def child_generator(seed: int, block: int, k: int) -> np.random.Generator:
    """The child stream ``k >= 1`` of block ``block``: ``SFC64(SeedSequence(seed, spawn_key=(block, k)))``.

    k = 1: the per-trial disturbance torques; k = 2: the per-trial sensor biases (every plant).
    """
    return np.random.Generator(np.random.SFC64(np.random.SeedSequence(seed, spawn_key=(block, k))))


def gauss_markov(noise: Array, step: float, correlation_time: float) -> None:
    """Colour white noise in place along its first (step) axis into first-order Gauss–Markov noise.

    ``noise[k]`` holds ``sigma * w_k`` with ``w_k`` independent standard normals; afterwards ``x_0 =
    sigma w_0`` and ``x_{k+1} = a x_k + sqrt(1 - a^2) sigma w_{k+1}``, ``a = exp(-step/correlation_time)``:
    the exact discretization of ``tau x' = -x + sqrt(2 tau) sigma xi`` at the step, stationary (variance
    ``sigma^2``) from the first step, with autocorrelation ``a^j`` at lag ``j`` steps.
    ``correlation_time = 0`` leaves the white noise unchanged.

    Examples
    --------
    >>> x = np.ones((3, 1))
    >>> gauss_markov(x, 1.0, 1.0)
    >>> a = math.exp(-1.0)
    >>> c = math.sqrt(1 - a * a)
    >>> bool(np.allclose(x[:, 0], [1.0, a + c, a * (a + c) + c]))
    True
    """
    if correlation_time == 0:
        return
    a = math.exp(-step / correlation_time)
    c = math.sqrt(-math.expm1(-2.0 * step / correlation_time))  # sqrt(1 - a^2), accurate for small h/tau
    for k in range(1, noise.shape[0]):
        noise[k] *= c
        noise[k] += a * noise[k - 1]


def per_trial(rng: np.random.Generator, mean: Array, std: Array, size: int) -> Array:
    """``size`` draws of ``N(mean, diag(std)^2)`` per component, shape ``(*mean.shape, size)``; a component
    of zero std is its mean exactly. Every component takes its normals from the stream whether dispersed or
    not, so one component's numbers do not depend on which others are dispersed."""
    mean, std = np.asarray(mean, dtype=float), np.asarray(std, dtype=float)
    out = np.repeat(mean[..., None], size, axis=-1)
    z = rng.standard_normal((*mean.shape, size))
    out += np.where(std[..., None] > 0, std[..., None] * z, 0.0)
    return out


def draw_block(scenario: Scenario, block: int, size: int) -> Draws:
    """The inertias and sensor noise of random-number block ``block`` (``size`` trials)."""
    return draw_blocks_sized(scenario, [block], [size])


def _fill(scenario: Scenario, block: int, draws: Draws, where: slice, scratch: Array | None) -> None:
    """Draw block ``block`` into ``draws[where]``: first its inertias, then its noise, step by step."""
    rng = block_generator(scenario.seed, block)
    i0, spread = scenario.inertia, scenario.inertia_spread
    lo, hi = i0 * (1 - spread), i0 * (1 + spread)
    size = where.stop - where.start
    draws.inertia[where] = lo + (hi - lo) * rng.random(size)
    if draws.noise is not None and scenario.noise_std > 0:
        if scratch is None or scratch.shape[2] != size:
            scratch = np.empty((scenario.steps, 2, size))
        rng.standard_normal(out=scratch)
        np.multiply(scratch, scenario.noise_std, out=draws.noise[:, :, where])
    elif draws.noise is not None:
        draws.noise[:, :, where] = 0.0
    if draws.disturbance is not None:
        std = np.array([scenario.disturbance_std])
        d = per_trial(child_generator(scenario.seed, block, 1), [scenario.disturbance_torque], std, size)
        draws.disturbance[where] = d[0]
    if draws.bias is not None:
        bias = per_trial(
            child_generator(scenario.seed, block, 2), scenario.sensor_bias, scenario.sensor_bias_std, size
        )
        draws.bias[:, where] = bias


def draw_blocks(scenario: Scenario, blocks: Sequence[int], reuse: Draws | None = None) -> Draws:
    """The draws of consecutive blocks side by side along the trial axis.

    ``reuse``: an earlier result of the same shape, whose arrays are overwritten instead of allocated anew
    (fresh memory for a (steps, 2, trials) array costs more page faults than drawing into warm memory).
    """
    sizes = block_sizes(scenario.trials)
    return draw_blocks_sized(scenario, blocks, [sizes[b] for b in blocks], reuse)


def draw_blocks_sized(
    scenario: Scenario, blocks: Sequence[int], sizes: Sequence[int], reuse: Draws | None = None
) -> Draws:
    """:func:`draw_blocks` with the blocks' sizes given."""
    m = sum(sizes)
    biased, disturbed = scenario.biased, scenario.disturbed
    noise_shape = (scenario.steps, 2, m) if scenario.noise_std > 0 or biased else None
    if (
        reuse is not None
        and reuse.inertia.shape == (m,)
        and getattr(reuse.noise, "shape", None) == noise_shape
        and (reuse.disturbance is None) != disturbed
        and (reuse.bias is None) != biased
    ):
        draws = reuse
    else:
        draws = Draws(
            np.empty(m),
            None if noise_shape is None else np.empty(noise_shape),
            np.empty(m) if disturbed else None,
            np.empty((2, m)) if biased else None,
        )
    scratch = None if noise_shape is None else np.empty((scenario.steps, 2, RNG_BLOCK))
    start = 0
    for b, size in zip(blocks, sizes, strict=True):
        _fill(scenario, b, draws, slice(start, start + size), scratch)
        start += size
    # elementwise over trials, so done once for the chunk rather than per block: the colouring of the white
    # draws, then the bias, once per step (held over its stages like the noise)
    if draws.noise is not None and scenario.noise_std > 0 and scenario.noise_correlation_time > 0:
        gauss_markov(draws.noise, scenario.step, scenario.noise_correlation_time)
    if draws.bias is not None:
        draws.noise[...] += draws.bias
    return draws


def integrate(controller: Controller, scenario: Scenario, draws: Draws, trajectories: bool = False) -> Run:
    """Integrate ``controller`` on the double integrator for every trial of ``draws``; see the module
    docstring. The samples are (final state error, final rate error, cost); the trajectories ``theta``,
    ``omega`` (m, steps + 1) and ``torque`` (m, steps), the torque at each step's start.

    The RK4 stages of the double integrator are written out: with ``theta' = omega`` the classic update
    ``theta + h/6 (omega + 2 omega_2 + 2 omega_3 + omega_4)`` is ``theta + h omega + h^2/6 (a1 + a2 + a3)``,
    the same formula in fewer operations. Only the sensed stage states are formed for the controller.
    """
    n, h = scenario.steps, scenario.step
    half, sixth, h2_6, h_12 = h / 2, h / 6, h * h / 6, h / 12
    t0 = scenario.start_time
    m = draws.inertia.shape[0]
    inv_inertia = 1.0 / draws.inertia
    continuous = scenario.update == "continuous"
    theta = np.full(m, scenario.theta0)
    omega = np.full(m, scenario.omega0)
    cost = np.zeros(m)
    if trajectories:
        th_rec, om_rec, tau_rec = np.empty((m, n + 1)), np.empty((m, n + 1)), np.empty((m, n))
        th_rec[:, 0], om_rec[:, 0] = theta, omega
    torque, sample, noise = controller.torque, controller.sample, draws.noise
    # the disturbance's acceleration d/I; None (no extra work) without one
    push = None if draws.disturbance is None else draws.disturbance * inv_inertia
    every = scenario.replan_every
    held = None
    theta_limit, rate_limit = (DIVERGENCE_FACTOR * x for x in _scales(scenario))
    theta0 = scenario.theta0
    with np.errstate(all="ignore"):  # a diverging trial is flagged below, not warned about per step
        for k in range(n):
            t = t0 + k * h
            if noise is None:
                n_om = 0.0
                th_hat, om_hat = theta, omega
            else:
                n_om = noise[k, 1]
                th_hat, om_hat = theta + noise[k, 0], omega + n_om
            if k % every == 0:  # RTOC's re-plan; between re-plans its last plan is held
                held = sample(t, th_hat, om_hat)
            tau1 = torque(t, th_hat, om_hat, held)
            a1 = tau1 * inv_inertia
            if push is not None:
                a1 = a1 + push
            if continuous:
                om2 = omega + half * a1
                tau2 = torque(t + half, th_hat + half * omega, om2 + n_om, held)
                a2 = tau2 * inv_inertia
                if push is not None:
                    a2 = a2 + push
                om3 = omega + half * a2
                tau3 = torque(t + half, th_hat + half * om2, om3 + n_om, held)
                a3 = tau3 * inv_inertia
                if push is not None:
                    a3 = a3 + push
                tau4 = torque(t + h, th_hat + h * om3, omega + h * a3 + n_om, held)
                a4 = tau4 * inv_inertia
                if push is not None:
                    a4 = a4 + push
                mid = a2 + a3
                theta = theta + h * omega + h2_6 * (a1 + mid)
                omega = omega + sixth * (a1 + a4 + 2 * mid)
                cost = cost + h_12 * (tau1 * tau1 + tau4 * tau4 + 2 * (tau2 * tau2 + tau3 * tau3))
            else:  # the control is held over the step: RK4 is exact for a constant acceleration
                theta = theta + h * omega + (h * half) * a1
                omega = omega + h * a1
                cost = cost + half * (tau1 * tau1)
            if trajectories:
                tau_rec[:, k] = tau1
                th_rec[:, k + 1], om_rec[:, k + 1] = theta, omega
        diverged = ~(np.isfinite(theta) & np.isfinite(omega) & np.isfinite(cost))
        diverged |= (np.abs(theta - theta0) > theta_limit) | (np.abs(omega) > rate_limit)
    samples = np.column_stack([theta - scenario.thetaf, omega - scenario.omegaf, cost])
    recorded = {"theta": th_rec, "omega": om_rec, "torque": tau_rec} if trajectories else None
    return Run(samples, diverged, recorded)


# --- issue 11: the step against the loop, and divergence on the manoeuvre's own scale -----------------------


class StepSizeWarning(UserWarning):
    """The integration step is stable but too coarse for the accuracy the tables print (4 significant
    digits); the message gives the largest step that is."""


def divergence_scale(scenario: Scenario) -> float:
    """The manoeuvre's own scale of angle, in rad: the largest of ``|thetaf - theta0|``, ``|omega0|*T``,
    ``|omegaf|*T``, the nominal plan's excursion from ``theta0`` and the sensor noise, divided by
    ``1 - inertia_spread`` (the lightest vehicle turns the nominal torque into that much more motion).

    A trial whose final ``|theta - theta0|`` exceeds :data:`DIVERGENCE_FACTOR` times it, or whose final rate
    exceeds that factor times the rate scale (the same quantities per unit time, and the noise per step),
    is diverged: no healthy trial of a stable loop gets there, while an RK4 blow-up (growth by
    ``|R(h*lambda)|`` per step) passes it long before it overflows.

    Examples
    --------
    >>> divergence_scale(Scenario(thetaf=9.5e5, inertia_spread=0.0))
    950000.0
    """
    return _scales(scenario)[0]


@functools.lru_cache(maxsize=256)
def _scales(scenario: Scenario) -> tuple[float, float]:
    """(angle scale, rate scale) of the manoeuvre, see :func:`divergence_scale` (cached: scenarios are
    frozen, and every chunk of a run asks)."""
    horizon, plan = scenario.horizon, scenario.plan
    t = scenario.start_time + horizon * np.linspace(0.0, 1.0, 201)
    excursion = float(np.max(np.abs(plan.angle(t) - scenario.theta0)))
    top_rate = float(np.max(np.abs(plan.rate(t))))
    angle = max(
        abs(scenario.thetaf - scenario.theta0),
        abs(scenario.omega0) * horizon,
        abs(scenario.omegaf) * horizon,
        excursion,
        scenario.noise_std,
        # issue 14: the open loop's drift under the disturbance, and the sensors' offsets (0 by default)
        (abs(scenario.disturbance_torque) + 3 * scenario.disturbance_std) * horizon**2 / scenario.inertia,
        *(abs(b) + 3 * s for b, s in zip(scenario.sensor_bias, scenario.sensor_bias_std, strict=True)),
        1e-9 * max(1.0, abs(scenario.theta0), abs(scenario.thetaf)),  # a zero manoeuvre without noise
    )
    rate = max(angle / horizon, top_rate, scenario.noise_std / scenario.step)
    lightest = 1.0 - scenario.inertia_spread
    return angle / lightest, rate / lightest


def _rk4_factor(z):
    """RK4's amplification of ``x' = lambda x`` over one step, ``z = h*lambda``."""
    return 1 + z * (1 + z * (1 / 2 + z * (1 / 6 + z / 24)))


def _loop_gains(controller) -> tuple[float, float] | None:
    """(KP, KV) of the P+V loop that closes around the plant at every RK4 stage, or None (open loop,
    RTOC: their torque within a step is a polynomial in t, which RK4 integrates exactly)."""
    if isinstance(controller, (PV, DIPatch, DIPatchTuned, CLIPatch, RTOCCLIPatch)):
        return float(controller.kp), float(controller.kv)
    return None


def _eigenvalues(kp: float, kv: float, inertia: Array) -> Array:
    """Roots of ``I s^2 + KV s + KP`` for each inertia, shape (len(inertia), 2), complex."""
    disc = np.sqrt((kv * kv - 4 * inertia * kp).astype(complex))
    return np.stack([(-kv + disc) / (2 * inertia), (-kv - disc) / (2 * inertia)], axis=1)


def _radius(h: float, kp: float, kv: float, inertia: Array, update: str) -> Array:
    """Spectral radius of the engine's one-step closed-loop transition, per inertia."""
    if update == "continuous":  # RK4 on x' = A x: the transition R(hA) has eigenvalues R(h*lambda)
        return np.abs(_rk4_factor(h * _eigenvalues(kp, kv, inertia))).max(axis=1)
    # zoh: tau = -KP theta - KV omega held over the step, integrated exactly (constant acceleration)
    a, b = kp / inertia, kv / inertia
    m = np.empty((inertia.size, 2, 2))
    m[:, 0, 0], m[:, 0, 1] = 1 - h * h * a / 2, h - h * h * b / 2
    m[:, 1, 0], m[:, 1, 1] = -h * a, 1 - h * b
    return np.abs(np.linalg.eigvals(m)).max(axis=1)


def eigenvalue_error(h: float, lam: Array) -> Array:
    """Relative error of the eigenvalues ``lam`` (..., k) that RK4 with step ``h`` realizes,
    ``|log(R(h*lam))/h - lam| / |lam|``, the worst over the last axis (every plant's accuracy check)."""
    lam = np.asarray(lam, dtype=complex)
    with np.errstate(all="ignore"):
        err = np.abs(np.log(_rk4_factor(h * lam)) / h - lam) / np.abs(lam)
    return np.where(np.abs(lam) > 0, err, 0.0).max(axis=-1)


def _eigenvalue_error(h: float, kp: float, kv: float, inertia: Array) -> Array:
    """:func:`eigenvalue_error` of the loop ``I s^2 + KV s + KP``, per inertia."""
    return eigenvalue_error(h, _eigenvalues(kp, kv, inertia))


def largest_step(ok, h: float) -> float:
    """The largest step in (0, h] for which ``ok(step)`` holds, by bisection (``ok`` holds near 0), rounded
    down to 4 significant digits (so that the step a message prints is itself one that holds)."""
    lo, hi = h, h
    while lo > 0 and not ok(lo):  # halve down to a step that holds (fast loops need tiny steps)
        lo, hi = lo / 2, lo
    if lo <= 0:
        return 0.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    unit = 10.0 ** (math.floor(math.log10(lo)) - 3)
    return math.floor(lo / unit) * unit


def _whole_step(scenario: Scenario, h: float) -> float:
    """The largest step <= h that divides the horizon (and the re-plan interval) into whole steps."""
    first = math.ceil(scenario.horizon / h * (1 - 1e-12))
    for n in range(max(first, 1), max(first, 1) + 10_000):
        step = scenario.horizon / n
        interval = scenario.replan_interval
        if interval is None or abs(interval / step - round(interval / step)) <= 1e-9 * interval / step:
            return step
    return scenario.horizon / first


def check_step(scenario: Scenario, controllers) -> None:
    """Relate the integration step to each controller's closed loop, at every inertia of the spread.

    Every feedback method of the double integrator closes the loop ``I s^2 + KV s + KP`` around the plant
    (P+V, the patching filters, rtoc_cli_patch's inner loop). Continuous update: the engine's step is RK4's
    transition ``R(hA)``, ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``; zoh: the held control's exact
    transition. Outside the stability region (spectral radius > 1 at some inertia) the trials grow without
    bound: ``ValueError`` naming the step, the method and the largest stable step. Stable, but with RK4
    misplacing a closed-loop eigenvalue by more than :data:`EIGENVALUE_TOLERANCE` (relative):
    :class:`StepSizeWarning`, once for all the methods concerned, with the largest step that is accurate.
    Open loop and RTOC apply a torque that is a polynomial in t over each step, integrated exactly, so
    neither the step nor RTOC's re-plan interval can make their integration unstable or inaccurate (the
    re-plan interval changes the method, which is its purpose). Controllers ctrlkit does not know are not
    checked; their blow-ups are still caught as divergence.
    """
    unstable, coarse = [], []
    for ctrl in controllers:
        gains = _loop_gains(ctrl)
        if gains is None:
            continue
        verdict = _analyse(scenario.step, scenario.update, scenario.inertia, scenario.inertia_spread, *gains)
        if verdict[0] == "unstable":
            unstable.append((verdict[1], ctrl.name, gains, verdict[2], verdict[3]))
        elif verdict[0] == "coarse":
            coarse.append((ctrl.name, verdict[1], verdict[2]))
    h, update = scenario.step, scenario.update
    if unstable:
        stable, name, (kp, kv), worst, growth = min(unstable)
        how = (
            "RK4's stability region"
            if update == "continuous"
            else "the stability region of the control held over each step (update='zoh')"
        )
        others = [u[1] for u in unstable if u[1] != name]
        also = f" (also for {', '.join(map(repr, others))})" if others else ""
        fix = (
            f"the largest stable step is {stable:.4g}, e.g. step={_whole_step(scenario, stable)!r}"
            if stable > 0
            else "no step is: check the gains and the inertia"
        )
        grows = f"grows by {growth:.3g} per step" if np.isfinite(growth) else "overflows within a step"
        raise ValueError(
            f"step={h!r} is outside {how} for method {name!r}{also}: its loop I*s^2 + KV*s + KP "
            f"(KP={kp:.6g}, KV={kv:.6g}) at inertia I={worst:.4g} {grows}; {fix}"
        )
    if coarse:
        safe = min(c[2] for c in coarse)
        names = ", ".join(repr(c[0]) for c in coarse)
        warnings.warn(
            f"step={h!r} is stable but too coarse for 4 significant digits for {names}: RK4 misplaces the "
            f"closed-loop eigenvalues by up to {max(c[1] for c in coarse):.1e} (relative); the largest safe "
            f"step is {safe:.4g}, e.g. step={_whole_step(scenario, safe)!r}",
            StepSizeWarning,
            stacklevel=user_stacklevel(),
        )


@functools.lru_cache(maxsize=1024)
def _analyse(h: float, update: str, i0: float, spread: float, kp: float, kv: float) -> tuple:
    """("unstable", largest stable step, worst inertia, growth per step) | ("coarse", eigenvalue error,
    largest safe step) | ("ok",) for the loop (KP, KV) at step h over the inertia spread (cached)."""
    inertia = np.linspace(i0 * (1 - spread), i0 * (1 + spread), 65) if spread > 0 else np.array([i0])

    def stable_at(x):
        r = _radius(x, kp, kv, inertia, update)
        return bool(np.all(np.isfinite(r)) and r.max() <= 1 + 1e-12)

    with np.errstate(all="ignore"):  # absurd inertias or gains: non-finite eigenvalues count as unstable
        radius = _radius(h, kp, kv, inertia, update)
        if not stable_at(h):
            worst = int(np.argmax(np.where(np.isfinite(radius), radius, np.inf)))
            return ("unstable", largest_step(stable_at, h), float(inertia[worst]), float(radius[worst]))
    if update == "continuous":
        with np.errstate(all="ignore"):
            err = float(_eigenvalue_error(h, kp, kv, inertia).max())
        if err > EIGENVALUE_TOLERANCE:
            safe = largest_step(
                lambda x: _eigenvalue_error(x, kp, kv, inertia).max() <= EIGENVALUE_TOLERANCE, h
            )
            return ("coarse", err, safe)
    return ("ok",)


def user_stacklevel() -> int:
    """The ``stacklevel`` that makes a warning raised by the caller point at the first frame outside
    ctrlkit (the user's line), however deep inside ctrlkit it is raised."""
    package = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(1), 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package + os.sep):
        frame, level = frame.f_back, level + 1
    return level
