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

Random numbers are laid out in fixed blocks of :data:`RNG_BLOCK` trials. Block ``b`` draws from its own
stream, ``SFC64(SeedSequence(seed, spawn_key=(b,)))``: first its inertias, then its noise for every step.
Every per-trial computation is elementwise, so a trial's result depends only on the scenario and its block,
never on how blocks are grouped into chunks or spread over workers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ctrlkit import _validation as v
from ctrlkit.controllers import Controller
from ctrlkit.scenario import Scenario

#: Trials per random-number block.
RNG_BLOCK = 1024
#: |theta| beyond this (or a non-finite state) marks a trial as diverged.
DIVERGENCE_LIMIT = 1e6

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
    """The random inputs of a group of trials: true inertias and held sensor noise (steps, 2, trials)."""

    inertia: Array
    noise: Array | None  # None when noise_std == 0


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


def draw_block(scenario: Scenario, block: int, size: int) -> Draws:
    """The inertias and sensor noise of random-number block ``block`` (``size`` trials)."""
    draws = Draws(np.empty(size), np.empty((scenario.steps, 2, size)) if scenario.noise_std > 0 else None)
    _fill(scenario, block, draws, slice(0, size), None)
    return draws


def _fill(scenario: Scenario, block: int, draws: Draws, where: slice, scratch: Array | None) -> None:
    """Draw block ``block`` into ``draws[where]``: first its inertias, then its noise, step by step."""
    rng = block_generator(scenario.seed, block)
    i0, spread = scenario.inertia, scenario.inertia_spread
    lo, hi = i0 * (1 - spread), i0 * (1 + spread)
    size = where.stop - where.start
    draws.inertia[where] = lo + (hi - lo) * rng.random(size)
    if draws.noise is not None:
        if scratch is None or scratch.shape[2] != size:
            scratch = np.empty((scenario.steps, 2, size))
        rng.standard_normal(out=scratch)
        np.multiply(scratch, scenario.noise_std, out=draws.noise[:, :, where])


def draw_blocks(scenario: Scenario, blocks: Sequence[int], reuse: Draws | None = None) -> Draws:
    """The draws of consecutive blocks side by side along the trial axis.

    ``reuse``: an earlier result of the same shape, whose arrays are overwritten instead of allocated anew
    (fresh memory for a (steps, 2, trials) array costs more page faults than drawing into warm memory).
    """
    sizes = block_sizes(scenario.trials)
    m = sum(sizes[b] for b in blocks)
    noise_shape = (scenario.steps, 2, m) if scenario.noise_std > 0 else None
    if (
        reuse is not None
        and reuse.inertia.shape == (m,)
        and getattr(reuse.noise, "shape", None) == noise_shape
    ):
        draws = reuse
    else:
        draws = Draws(np.empty(m), None if noise_shape is None else np.empty(noise_shape))
    scratch = None if noise_shape is None else np.empty((scenario.steps, 2, RNG_BLOCK))
    start = 0
    for b in blocks:
        _fill(scenario, b, draws, slice(start, start + sizes[b]), scratch)
        start += sizes[b]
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
    every = scenario.replan_every
    held = None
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
            if continuous:
                om2 = omega + half * a1
                tau2 = torque(t + half, th_hat + half * omega, om2 + n_om, held)
                a2 = tau2 * inv_inertia
                om3 = omega + half * a2
                tau3 = torque(t + half, th_hat + half * om2, om3 + n_om, held)
                a3 = tau3 * inv_inertia
                tau4 = torque(t + h, th_hat + h * om3, omega + h * a3 + n_om, held)
                a4 = tau4 * inv_inertia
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
        diverged |= np.abs(theta) > DIVERGENCE_LIMIT
    samples = np.column_stack([theta - scenario.thetaf, omega - scenario.omegaf, cost])
    recorded = {"theta": th_rec, "omega": om_rec, "torque": tau_rec} if trajectories else None
    return Run(samples, diverged, recorded)
