"""Figures: time responses of one method, and the paper's Figure 2 (final states with sigma ellipses)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ctrlkit.simulate import SimulationResult

__all__ = ["covariance_ellipse", "plot_time_response"]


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
    plan = result.scenario.plan
    t = result.time
    shown = range(min(int(trials), result.theta.shape[0]))
    series = [
        ("angle θ", result.theta, plan.angle(t), t),
        ("rate ω", result.omega, plan.rate(t), t),
        ("torque τ", result.torque, plan.torque(t[:-1]), t[:-1]),
    ]
    for axis, (label, data, nominal, time) in zip(axes, series, strict=True):
        for i in shown:
            axis.plot(time, data[i], lw=0.8, alpha=0.7, label=f"trial {i} (I = {result.inertia[i]:.3f})")
        axis.plot(time, nominal, "k--", lw=1.2, label="minimum-energy plan")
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
