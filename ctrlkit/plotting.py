"""Figures: time responses of one method, and the paper's Figure 2 (final states with sigma ellipses)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ctrlkit.montecarlo import ComparisonResult
    from ctrlkit.simulate import SimulationResult

__all__ = ["PAPER_TITLES", "covariance_ellipse", "plot_final_states", "plot_time_response"]


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def plot_time_response(result: SimulationResult, trials: int = 5, ax=None):
    """Angle, rate and torque against time: the nominal plan (dashed) and a few simulated trials.

    ``result`` must come from ``simulate(..., trajectories=True)``. With ``ax`` (a sequence of three axes)
    the curves go there; otherwise a new figure is made. Returns the figure.
    """
    if result.theta is None:
        raise ValueError("this result has no trajectories: simulate it with trajectories=True")
    plt = _pyplot()
    if ax is None:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 7), layout="constrained")
    else:
        axes = list(ax)
        fig = axes[0].figure
    from ctrlkit.filters import NOMINAL_METHODS, nominal_response

    t = result.time
    if result.method in NOMINAL_METHODS:
        nominal = nominal_response(result.method, result.scenario, t).outputs
        nominal_label = "nominal (noise-free, I = I0)"
    else:  # RTOC and its patch fly the plan itself when nothing disturbs them
        plan = result.scenario.plan
        nominal = np.array([plan.angle(t), plan.rate(t), plan.torque(t)])
        nominal_label = "minimum-energy plan"
    shown = range(min(int(trials), result.theta.shape[0]))
    series = [
        ("angle θ", result.theta, nominal[0], t),
        ("rate ω", result.omega, nominal[1], t),
        ("torque τ", result.torque, nominal[2][:-1], t[:-1]),
    ]
    for axis, (label, data, reference, time) in zip(axes, series, strict=True):
        for i in shown:
            axis.plot(time, data[i], lw=0.8, alpha=0.7, label=f"trial {i} (I = {result.inertia[i]:.3f})")
        axis.plot(time, reference, "k--", lw=1.2, label=nominal_label)
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small", loc="best")
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title(f"{result.method}: {len(shown)} of {result.scenario.trials} trials")
    return fig


def covariance_ellipse(mean, cov, k: float, points: int = 200) -> np.ndarray:
    """Points (points, 2) on the k-sigma ellipse ``(x - mean)^T cov^-1 (x - mean) = k^2``.

    Examples
    --------
    >>> pts = covariance_ellipse([1, 2], [[4, 0], [0, 1]], k=2.0)
    >>> d = pts - [1, 2]
    >>> bool(np.allclose((d[:, 0] / 2) ** 2 + d[:, 1] ** 2, 2.0**2))
    True
    """
    mean = np.asarray(mean, dtype=float)
    vals, vecs = np.linalg.eigh(np.asarray(cov, dtype=float))
    vals = np.clip(vals, 0.0, None)
    angle = np.linspace(0, 2 * np.pi, points)
    circle = np.stack([np.cos(angle), np.sin(angle)])
    return (mean[:, None] + k * vecs @ (np.sqrt(vals)[:, None] * circle)).T


#: Figure 2's panel titles (paper, Figure 2 caption), by method.
PAPER_TITLES = {
    "pv": "(a) P+V control",
    "open_loop": "(b) open-loop optimal feedforward control",
    "rtoc": "(c) real-time optimal control",
    "di_patch": "(d) double-integrator patching filter",
    "di_patch_tuned": "(e) double-integrator patching filter, gain-tuned",
    "cli_patch": "(f) control-law inversion patching filter",
    "rtoc_cli_patch": "(g) RTOC with control-law inversion patching filter",
}


def plot_final_states(result: ComparisonResult, fig=None, sigmas=(1, 2, 3)):
    """The paper's Figure 2: per method, final state theta(tf) against final rate omega(tf).

    Each trial is a point (when the result kept them); the 1, 2 and 3 sigma ellipses of the sample
    covariance surround them; axes are equal. Returns the matplotlib figure.
    """
    plt = _pyplot()
    names = result.methods
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    if fig is None:
        fig = plt.figure(figsize=(4.2 * cols, 4.0 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    sc = result.scenario
    target = np.array([sc.thetaf, sc.omegaf])
    kp, kv = sc.gains
    for ax, name in zip(axes, names, strict=False):
        st = result.statistics[name]
        mean = target + np.array([st.final_state_error.mean, st.final_rate_error.mean])
        cov = st.covariance[:2, :2]
        if result.samples is not None:
            pts = result.samples[name][:, :2] + target
            ax.plot(pts[:, 0], pts[:, 1], ".", ms=2, alpha=0.5, color="tab:blue", label="trials")
        for k, style in zip(sigmas, ("-", "--", ":"), strict=False):
            ring = covariance_ellipse(mean, cov, k)
            ax.plot(ring[:, 0], ring[:, 1], style, color="tab:red", lw=1.0, label=f"{k}σ")
        ax.plot(*target, "k+", ms=10, label="target")
        gains = ""
        if name in ("pv", "di_patch", "cli_patch"):
            gains = f"\nKP = {kp:.2f}, KV = {kv:.2f}"
        elif name == "di_patch_tuned":
            gains = f"\nKP = {sc.kp_tuned:.0f}, KV = {kv:.2f}"
        ax.set_title(PAPER_TITLES.get(name, name) + gains, fontsize="medium")
        ax.set_xlabel("final state θ(tf)")
        ax.set_ylabel("final rate ω(tf)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(useOffset=False)
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    axes[0].legend(fontsize="small", loc="best")
    fig.suptitle(
        f"Monte Carlo, n = {sc.trials}: noise σ = {sc.noise_std:g}, I = {sc.inertia:g} ± "
        f"{100 * sc.inertia_spread:g} %, RK4 h = {sc.step:g} s"
    )
    return fig
