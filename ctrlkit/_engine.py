"""The fixed-step RK4 batch engine and the random draws it runs on.

Semantics (DESIGN.md, the contract that makes the numbers comparable with the paper's Simulink runs):

- plant ``I*theta'' = tau`` per trial, ``I ~ Uniform(I0*(1-spread), I0*(1+spread))``;
- sensors ``theta_hat = theta + n_theta``, ``omega_hat = omega + n_omega``, independent N(0, sigma^2) drawn
  once per step and held over that step's four RK4 stages;
- classic RK4 with step h on [t0, tf], ``t_k = t0 + k*h``; controls evaluated at every stage
  ("continuous") or at ``t_k`` and held ("zoh"); the cost ``J = 1/2 integral(tau^2)`` is an extra state
  integrated by the same RK4.

Random numbers are laid out in fixed blocks of :data:`RNG_BLOCK` trials. Block ``b`` draws from its own
stream, ``SeedSequence(seed, spawn_key=(b,))``: first its inertias, then its noise for every step. Every
per-trial computation is elementwise, so a trial's result depends only on the scenario and its block, never
on how blocks are grouped into chunks or spread over workers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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
    if isinstance(chunk_blocks, bool) or not isinstance(chunk_blocks, int | np.integer) or chunk_blocks < 1:
        raise ValueError(f"chunk_blocks must be an integer >= 1, got {chunk_blocks!r}")
    nblocks = len(block_sizes(trials))
    return [range(b, min(b + chunk_blocks, nblocks)) for b in range(0, nblocks, chunk_blocks)]


@dataclass(frozen=True)
class Draws:
    """The random inputs of a group of trials: true inertias and held sensor noise (steps, 2, trials)."""

    inertia: Array
    noise: Array | None  # None when noise_std == 0


def draw_block(scenario: Scenario, block: int, size: int) -> Draws:
    """The inertias and sensor noise of random-number block ``block`` (``size`` trials)."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(scenario.seed, spawn_key=(block,))))
    i0, spread = scenario.inertia, scenario.inertia_spread
    inertia = rng.uniform(i0 * (1 - spread), i0 * (1 + spread), size)
    noise = None
    if scenario.noise_std > 0:
        noise = rng.standard_normal((scenario.steps, 2, size))
        noise *= scenario.noise_std
    return Draws(inertia, noise)


def draw_blocks(scenario: Scenario, blocks: Sequence[int]) -> Draws:
    """The draws of several consecutive blocks, concatenated along the trial axis."""
    sizes = block_sizes(scenario.trials)
    parts = [draw_block(scenario, b, sizes[b]) for b in blocks]
    inertia = np.concatenate([p.inertia for p in parts])
    noise = None if parts[0].noise is None else np.concatenate([p.noise for p in parts], axis=2)
    return Draws(inertia, noise)


@dataclass
class Run:
    """What integrating one controller over a group of trials produced."""

    final_state_error: Array
    final_rate_error: Array
    cost: Array
    diverged: NDArray[np.bool_]
    theta: Array | None = None  # (trials, steps + 1), only when trajectories are recorded
    omega: Array | None = None
    torque: Array | None = None  # (trials, steps): the torque at each step's start


def integrate(controller: Controller, scenario: Scenario, draws: Draws, trajectories: bool = False) -> Run:
    """Integrate ``controller`` on the plant for every trial of ``draws``; see the module docstring."""
    n, h = scenario.steps, scenario.step
    half, sixth = h / 2, h / 6
    t0 = scenario.start_time
    m = draws.inertia.shape[0]
    inv_inertia = 1.0 / draws.inertia
    continuous = scenario.update == "continuous"
    theta = np.full(m, scenario.theta0)
    omega = np.full(m, scenario.omega0)
    cost = np.zeros(m)
    zero = np.zeros(m)
    if trajectories:
        th_rec, om_rec, tau_rec = np.empty((m, n + 1)), np.empty((m, n + 1)), np.empty((m, n))
        th_rec[:, 0], om_rec[:, 0] = theta, omega
    torque = controller.torque
    with np.errstate(all="ignore"):  # a diverging trial is flagged below, not warned about per step
        for k in range(n):
            t = t0 + k * h
            n_th, n_om = (zero, zero) if draws.noise is None else (draws.noise[k, 0], draws.noise[k, 1])
            held = controller.sample(t, theta + n_th, omega + n_om)
            tau1 = torque(t, theta + n_th, omega + n_om, held)
            a1 = tau1 * inv_inertia
            th2, om2 = theta + half * omega, omega + half * a1
            tau2 = torque(t + half, th2 + n_th, om2 + n_om, held) if continuous else tau1
            a2 = tau2 * inv_inertia
            th3, om3 = theta + half * om2, omega + half * a2
            tau3 = torque(t + half, th3 + n_th, om3 + n_om, held) if continuous else tau1
            a3 = tau3 * inv_inertia
            th4, om4 = theta + h * om3, omega + h * a3
            tau4 = torque(t + h, th4 + n_th, om4 + n_om, held) if continuous else tau1
            a4 = tau4 * inv_inertia
            if trajectories:
                tau_rec[:, k] = tau1
            theta = theta + sixth * (omega + 2 * om2 + 2 * om3 + om4)
            omega = omega + sixth * (a1 + 2 * a2 + 2 * a3 + a4)
            cost = cost + sixth * 0.5 * (tau1 * tau1 + 2 * (tau2 * tau2) + 2 * (tau3 * tau3) + tau4 * tau4)
            if trajectories:
                th_rec[:, k + 1], om_rec[:, k + 1] = theta, omega
        diverged = ~(np.isfinite(theta) & np.isfinite(omega) & np.isfinite(cost))
        diverged |= np.abs(theta) > DIVERGENCE_LIMIT
    run = Run(theta - scenario.thetaf, omega - scenario.omegaf, cost, diverged)
    if trajectories:
        run.theta, run.omega, run.torque = th_rec, om_rec, tau_rec
    return run
