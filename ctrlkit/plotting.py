"""Figures: time responses of one method, and the paper's Figure 2 (final states with sigma ellipses)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ctrlkit.montecarlo import ComparisonResult
    from ctrlkit.simulate import SimulationResult

__all__ = [
    "METHOD_COLORS",
    "PAPER_TITLES",
    "covariance_ellipse",
    "method_color",
    "plot_final_states",
    "plot_final_states_rigid_body",
    "plot_patch_tracking",
    "plot_plan",
    "plot_step_responses",
    "plot_sweep",
    "plot_time_response",
    "plot_time_response_rigid_body",
]


#: One colour per method in every figure (and notebook): import it rather than choosing colours again.
METHOD_COLORS = {
    "pv": "tab:blue",
    "open_loop": "tab:orange",
    "rtoc": "tab:green",
    "di_patch": "tab:red",
    "di_patch_tuned": "tab:purple",
    "cli_patch": "tab:brown",
    "rtoc_cli_patch": "tab:pink",
}
_SPARE_COLORS = ("tab:olive", "tab:cyan", "tab:gray", "navy", "teal", "darkgoldenrod", "crimson")

#: Units of the figures of merit (J = 1/2 integral of tau^2 dt).
METRIC_UNITS = {
    "final_state_error": "rad",
    "final_rate_error": "rad/s",
    "cost": "N²·m²·s",
    "final_attitude_error": "rad",
    **{f"final_error_{a}": "rad" for a in "xyz"},
    **{f"final_rate_{a}": "rad/s" for a in "xyz"},
}
#: The rigid body's per-axis figures of merit (final error rotation vector and rate, B-components).
_AXES = "xyz"


def method_color(name: str) -> str:
    """The colour of ``name`` in every figure: :data:`METHOD_COLORS`, or a fixed spare colour for others.

    Examples
    --------
    >>> method_color("pv"), method_color("rtoc[pinv]") == method_color("rtoc")
    ('tab:blue', True)
    """
    base = name.split("[", 1)[0]
    if base in METHOD_COLORS:
        return METHOD_COLORS[base]
    return _SPARE_COLORS[sum(map(ord, name)) % len(_SPARE_COLORS)]


def _rtoc_switch_time(scenario) -> float | None:
    """When RTOC hands over to the open-loop plan: ``|det T| = (tf - t)^4/12 < det_threshold``."""
    if scenario.det_threshold <= 0:
        return None
    t = scenario.final_time - (12 * scenario.det_threshold) ** 0.25
    return max(t, scenario.start_time)


def _readable_ticks(ax) -> None:
    """At most 5 ticks, with an offset for tiny spreads around a large value (degenerate spreads)."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(nbins=4, min_n_ticks=2))
        formatter = ScalarFormatter(useOffset=True)
        formatter.set_powerlimits((-3, 4))
        axis.set_major_formatter(formatter)


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def _figure_axes(ax, rows: int, figsize: tuple[float, float]):
    """``(figure, list of axes)``: the given axes, or a new column of ``rows`` axes sharing x."""
    if ax is None:
        _, axes = _pyplot().subplots(rows, 1, sharex=True, figsize=figsize, layout="constrained")
    else:
        axes = ax
    axes = list(np.atleast_1d(axes))
    return axes[0].figure, axes


def plot_time_response(result: SimulationResult, trials: int = 5, ax=None):
    """Angle, rate and torque against time: the nominal plan (dashed) and a few simulated trials.

    ``result`` must come from ``simulate(..., trajectories=True)`` (or :func:`ctrlkit.replay`). With ``ax``
    (a sequence of three axes) the curves go there; otherwise a new figure is made. Returns the figure. A
    rigid-body result is drawn by :func:`plot_time_response_rigid_body`.
    """
    if _is_rigid_body(result.scenario):
        return plot_time_response_rigid_body(result, trials=trials, ax=ax)
    if result.theta is None:
        raise ValueError("this result has no trajectories: simulate it with trajectories=True")
    fig, axes = _figure_axes(ax, 3, (7, 7))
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
        ("angle θ [rad]", result.theta, nominal[0], t),
        ("rate ω [rad/s]", result.omega, nominal[1], t),
        ("torque τ [N·m]", result.torque, nominal[2][:-1], t[:-1]),
    ]
    switch = _rtoc_switch_time(result.scenario) if result.method.startswith("rtoc") else None
    for axis, (label, data, reference, time) in zip(axes, series, strict=True):
        for i in shown:
            axis.plot(
                time, data[i], lw=0.8, alpha=0.7, label=f"trial {i} (I = {result.inertia[i]:.3f} kg·m²)"
            )
        axis.plot(time, reference, "k--", lw=1.2, label=nominal_label)
        if switch is not None:
            axis.axvline(switch, color="0.4", ls=":", lw=1.2, label=f"RTOC → open loop at t = {switch:.3f} s")
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
        _readable_ticks(axis)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize="small", loc="outside lower center", ncols=2)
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
    covariance surround them; axes are equal. Returns the matplotlib figure. A rigid-body result is drawn by
    :func:`plot_final_states_rigid_body`.
    """
    if _is_rigid_body(result.scenario):
        return plot_final_states_rigid_body(result, fig=fig, sigmas=sigmas)
    plt = _pyplot()
    import matplotlib.patheffects as pe

    names = result.methods
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    if fig is None:
        fig = plt.figure(figsize=(4.2 * cols, 4.0 * rows + 0.6), layout="constrained")
    # the methods are compared on the same scale: shared axes
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True).ravel()
    sc = result.scenario
    target = np.array([sc.thetaf, sc.omegaf])
    kp, kv = sc.gains
    halo = [pe.withStroke(linewidth=3.0, foreground="white")]  # readable over a dense scatter
    extent = [np.inf, -np.inf, np.inf, -np.inf]
    for ax, name in zip(axes, names, strict=False):
        st = result.statistics[name]
        mean = target + np.array([st.final_state_error.mean, st.final_rate_error.mean])
        cov = st.covariance[:2, :2]
        color = method_color(name)
        if result.samples is not None:
            pts = result.samples[name][:, :2] + target
            n = len(pts)
            # 1e3 to 1e6 points: smaller and fainter as they grow, rasterized so a vector file stays small
            ax.plot(
                pts[:, 0], pts[:, 1], ".", color=color, ms=max(0.5, 3.0 / max(1.0, np.log10(n) - 2)),
                alpha=float(np.clip(30 / np.sqrt(n), 0.03, 0.6)), label="trials", zorder=1, rasterized=True,
            )  # fmt: skip
        for k, style in zip(sigmas, ("-", "--", ":"), strict=False):
            ring = covariance_ellipse(mean, cov, k)
            ax.plot(
                ring[:, 0],
                ring[:, 1],
                style,
                color="black",
                lw=1.3,
                label=f"{k}σ",
                zorder=3,
                path_effects=halo,
            )
            if np.all(np.isfinite(ring)):
                extent = [
                    min(extent[0], ring[:, 0].min()), max(extent[1], ring[:, 0].max()),
                    min(extent[2], ring[:, 1].min()), max(extent[3], ring[:, 1].max()),
                ]  # fmt: skip
        # the mean, visible even when the spread is degenerate (no noise, no inertia spread)
        ax.plot(*mean, "o", mfc="none", mec=color, ms=7, mew=1.5, label="mean", zorder=4, path_effects=halo)
        ax.plot(*target, "+", color="black", ms=12, mew=1.5, label="target", zorder=5)
        gains = ""
        if name in ("pv", "di_patch", "cli_patch"):
            gains = f"\nKP = {kp:.2f} N·m/rad, KV = {kv:.2f} N·m·s/rad"
        elif name == "di_patch_tuned":
            gains = f"\nKP = {sc.kp_tuned:.0f} N·m/rad, KV = {kv:.2f} N·m·s/rad"
        ax.set_title(PAPER_TITLES.get(name, name) + gains, fontsize="medium", color=color)
        ax.set_xlabel("final state θ(tf) [rad]")
        ax.set_ylabel("final rate ω(tf) [rad/s]")
        ax.grid(True, alpha=0.3)
        if result.samples is None:
            ax.text(
                0.02, 0.02, f"scatter not kept ({sc.trials} trials): ellipses from the streamed statistics",
                transform=ax.transAxes, fontsize="x-small", color="0.3", va="bottom",
            )  # fmt: skip
    # limits: the largest 3-sigma ellipse and the target, never narrower than round-off around them
    xs = [extent[0], extent[1], target[0]]
    ys = [extent[2], extent[3], target[1]]
    xs, ys = [x for x in xs if np.isfinite(x)], [y for y in ys if np.isfinite(y)]
    for setter, values, centre in ((axes[0].set_xlim, xs, target[0]), (axes[0].set_ylim, ys, target[1])):
        lo, hi = min(values), max(values)
        floor = 1e-6 * max(1.0, abs(centre))  # a degenerate spread (no noise, no inertia spread)
        pad = max(0.08 * (hi - lo), floor)
        setter(lo - pad, hi + pad)
    for ax in axes[: len(names)]:
        _readable_ticks(ax)
        ax.tick_params(labelbottom=True, labelleft=True)
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize="small", loc="outside lower center", ncols=len(labels))
    fig.suptitle(
        f"Monte Carlo, n = {sc.trials}: noise σ = {sc.noise_std:g} rad, rad/s; I = {sc.inertia:g} kg·m² ± "
        f"{100 * sc.inertia_spread:g} %; RK4 h = {sc.step:g} s"
    )
    return fig


def plot_step_responses(designs, labels=None, ax=None, settling_band: float = 0.02):
    """Unit step responses of P+V closed loops, with the settling band and each measured settling time.

    ``designs`` is a sequence of :class:`ctrlkit.PVDesign`. Returns the figure.
    """
    import control as ct

    fig, (ax,) = _figure_axes(ax, 1, (7, 4))
    labels = labels or [f"ξ = {d.damping_ratio:.2g}, ts = {d.settling_time:.3g} s" for d in designs]
    horizon = 1.5 * max(d.settling_time for d in designs)
    t = np.linspace(0, horizon, 2000)
    for d, label in zip(designs, labels, strict=True):
        resp = ct.step_response(d.closed_loop, t)
        (line,) = ax.plot(resp.time, resp.outputs, label=label)
        measured = d.step_info(settling_band=settling_band)
        ax.axvline(measured.settling_time, color=line.get_color(), ls=":", lw=1)
        ax.axvline(d.settling_time, color=line.get_color(), ls="--", lw=1)
    ax.axhspan(
        1 - settling_band, 1 + settling_band, color="0.85", zorder=0, label=f"±{100 * settling_band:g} % band"
    )
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("θ / θd [rad/rad]")
    ax.set_title("step responses: dashed = formula ts, dotted = measured ts")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_plan(plan, ax=None, points: int = 201):
    """The minimum-energy plan: θ*(t), ω*(t) and τ*(t) on three axes. Returns the figure."""
    fig, axes = _figure_axes(ax, 3, (6, 6))
    t = np.linspace(plan.t0, plan.tf, points)
    for axis, values, label in zip(
        axes,
        (plan.angle(t), plan.rate(t), plan.torque(t)),
        ("θ* [rad]", "ω* [rad/s]", "τ* [N·m]"),
        strict=True,
    ):
        axis.plot(t, values)
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    kind = (
        "fixed end point" if plan.terminal_weight is None else f"free end point, w = {plan.terminal_weight:g}"
    )
    axes[0].set_title(f"minimum-energy plan ({kind}), J* = {plan.cost:.4g}")
    return fig


def plot_patch_tracking(scenario, methods=("di_patch", "di_patch_tuned", "cli_patch"), ax=None):
    """Noise-free tracking of θ* by the patching filters (``control.forced_response``): θ(t) and θ - θ*."""
    from ctrlkit.filters import nominal_response

    fig, axes = _figure_axes(ax, 2, (7, 6))
    t = scenario.start_time + scenario.step * np.arange(scenario.steps + 1)
    optimal = scenario.plan.angle(t)
    axes[0].plot(t, optimal, "k--", label="θ* (the plan)")
    for m in methods:
        theta = nominal_response(m, scenario).outputs[0]
        axes[0].plot(t, theta, color=method_color(m), label=PAPER_TITLES.get(m, m))
        axes[1].plot(t, theta - optimal, color=method_color(m))
    axes[0].set_ylabel("θ(t) [rad]")
    axes[1].set_ylabel("θ(t) − θ*(t) [rad]")
    axes[1].set_xlabel("time t [s]")
    for axis in axes:
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small")  # the figure's one legend: the lower panel has the same lines
    axes[0].set_title("noise-free, I = I0: which filter lets the loop fly the plan")
    return fig


def plot_sweep(
    results,
    parameter: str | None = None,
    metric: str | None = None,
    ax=None,
    *,
    statistic: str = "std",
    errorbars: str = "sem",
):
    """A figure of merit against a swept scenario parameter, one line per method.

    Parameters
    ----------
    results : dict
        Maps each parameter value to a :class:`ctrlkit.ComparisonResult` (as :func:`ctrlkit.sweep` returns).
    parameter : str, optional
        The x-axis label; default: the scenario field that differs between the runs.
    metric : str, optional
        The figure of merit; default: the plant's first (final state or attitude error).
    ax : matplotlib axes, optional
        Draw there instead of a new figure.
    statistic : {"std", "mean"}, default "std"
        ``"std"``: the metric's standard deviation on a log axis (values below 1e-12 of the largest, i.e.
        round-off, are drawn on a floor). ``"mean"``: the metric's mean on a linear axis with error bars.
    errorbars : {"sem", "std"}, default "sem"
        With ``statistic="mean"``: the bars are plus or minus the standard error of the mean,
        ``std/sqrt(trials)`` (``"sem"``, how well the mean is known), or the standard deviation over the
        trials (``"std"``, the trial-to-trial spread). The axis label says which.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import ctrlkit as ck
    >>> runs = ck.sweep("noise_std", [0.0, 0.02], ["pv"], ck.Scenario(trials=50))
    >>> fig = plot_sweep(runs, metric="final_rate_error", statistic="mean")
    >>> fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()
    ('noise_std', 'mean final rate error ± standard error [rad/s]')
    """
    if statistic not in ("std", "mean"):
        raise ValueError(f"statistic must be 'std' or 'mean', got {statistic!r}")
    if errorbars not in ("sem", "std"):
        raise ValueError(f"errorbars must be 'sem' (standard error) or 'std', got {errorbars!r}")
    values = list(results)
    if not values:
        raise ValueError("results is empty: give the dict that ctrlkit.sweep returns")
    first = results[values[0]]
    metric = first.metrics[0] if metric is None else metric
    if metric not in first.metrics:
        raise ValueError(f"metric must be one of {', '.join(first.metrics)}, got {metric!r}")
    if parameter is None:
        parameter = _swept_field([results[v].scenario for v in values])
    fig, (ax,) = _figure_axes(ax, 1, (7, 4))
    methods = first.methods
    unit = METRIC_UNITS.get(metric, "")
    x = np.array(values, dtype=float) if _numeric(values) else np.arange(len(values))
    if statistic == "mean":
        # the methods' bars side by side around each value (the points stay on it), so none hides another
        span = float(np.ptp(x)) if x.size > 1 else 1.0
        for n, m in enumerate(methods):
            dodge = (n - (len(methods) - 1) / 2) * 0.012 * span
            moments = [results[v].statistics[m][metric] for v in values]
            mean = np.array([mo.mean for mo in moments], dtype=float)
            bar = np.array([mo.standard_error if errorbars == "sem" else mo.std for mo in moments])
            color = method_color(m)
            ax.plot(x, mean, "o-", color=color, label=m)
            ax.errorbar(x + dodge, mean, yerr=bar, fmt="none", ecolor=color, capsize=3, lw=1)
        what = "standard error" if errorbars == "sem" else "std over the trials"
        ax.set_ylabel(f"mean {metric.replace('_', ' ')} ± {what}" + (f" [{unit}]" if unit else ""))
    else:
        curves = {
            m: np.array([results[v].statistics[m][metric].std for v in values], dtype=float) for m in methods
        }
        top = max((np.nanmax(c) for c in curves.values() if np.any(np.isfinite(c))), default=1.0)
        # a log axis down to 1e-12 of the largest value: below that is round-off (e.g. the spread of a
        # noise-free run), drawn on the floor instead of stretching the axis over twenty decades
        floor = top * 1e-12 if top > 0 else 1e-300
        clipped = False
        for m, c in curves.items():
            low = c < floor
            clipped |= bool(np.any(low))
            ax.plot(x, np.where(low, floor, c), "o-", color=method_color(m), label=m)
        ax.set_ylabel(f"std of {metric.replace('_', ' ')}" + (f" [{unit}]" if unit else ""))
        ax.set_yscale("log")
        ax.set_ylim(bottom=floor / 2 if clipped else None)
        if clipped:
            ax.axhline(floor, color="0.5", lw=0.8, ls=":", label="≤ round-off (1e-12 of the largest)")
    if not _numeric(values):
        ax.set_xticks(x, [str(v) for v in values])
    ax.set_xlabel(parameter)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def _numeric(values) -> bool:
    return all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in values
    )


def _swept_field(scenarios) -> str:
    """The name of the one scenario field that differs between ``scenarios`` ("value" if none or several)."""
    import dataclasses

    if not scenarios or not dataclasses.is_dataclass(scenarios[0]):
        return "value"
    names = [
        f.name
        for f in dataclasses.fields(scenarios[0])
        if any(getattr(sc, f.name) != getattr(scenarios[0], f.name) for sc in scenarios[1:])
    ]
    return names[0] if len(names) == 1 else "value"


# ------------------------------------------------------------------------------------------ rigid body


def _is_rigid_body(scenario) -> bool:
    from ctrlkit.scenario import Scenario

    if isinstance(scenario, Scenario):
        return False
    from ctrlkit._plant import plant_for

    return plant_for(scenario).name == "rigid-body"


#: Colours of the body axes x, y, z in the rigid body's time responses.
AXIS_COLORS = ("crimson", "seagreen", "royalblue")


def plot_final_states_rigid_body(result: ComparisonResult, fig=None, sigmas=(1, 2, 3)):
    """The Figure 2 analogue for the rigid body: per method (rows) and body axis x, y, z (columns), the final
    attitude error component against the final rate component, with 1, 2 and 3 sigma ellipses.

    The attitude error is the rotation vector of ``C_BF`` at tf (rad), the rate ``omega_BN_B(tf)`` (rad/s),
    both in B-components; the target is the origin. The ellipses come from the streamed covariance of each
    pair (so they are drawn for any number of trials); the points are drawn when the result kept them. All
    panels share their axes, as in the one-axis Figure 2. Returns the matplotlib figure.
    """
    plt = _pyplot()
    import matplotlib.patheffects as pe

    names = result.methods
    metrics = result.metrics
    pairs = [(metrics.index(f"final_error_{a}"), metrics.index(f"final_rate_{a}")) for a in _AXES]
    rows = len(names)
    if fig is None:
        fig = plt.figure(figsize=(11.0, 2.9 * rows + 0.9), layout="constrained")
    axes = fig.subplots(rows, 3, squeeze=False, sharex=True, sharey=True)
    sc = result.scenario
    halo = [pe.withStroke(linewidth=3.0, foreground="white")]
    extent = [0.0, 0.0, 0.0, 0.0]  # the target (0, 0) is always inside
    for r, name in enumerate(names):
        st = result.statistics[name]
        color = method_color(name)
        for c, (i, j) in enumerate(pairs):
            ax = axes[r, c]
            mean = np.array([st.moments[metrics[i]].mean, st.moments[metrics[j]].mean])
            cov = st.covariance[np.ix_([i, j], [i, j])]
            if result.samples is not None:
                pts = result.samples[name][:, [i, j]]
                n = len(pts)
                ax.plot(
                    pts[:, 0], pts[:, 1], ".", color=color, ms=max(0.5, 3.0 / max(1.0, np.log10(n) - 2)),
                    alpha=float(np.clip(30 / np.sqrt(n), 0.03, 0.6)), label="trials", zorder=1,
                    rasterized=True,
                )  # fmt: skip
            for k, style in zip(sigmas, ("-", "--", ":"), strict=False):
                ring = covariance_ellipse(mean, cov, k)
                ax.plot(
                    ring[:, 0], ring[:, 1], style, color="black", lw=1.2, label=f"{k}σ", zorder=3,
                    path_effects=halo,
                )  # fmt: skip
                if np.all(np.isfinite(ring)):
                    extent = [
                        min(extent[0], ring[:, 0].min()), max(extent[1], ring[:, 0].max()),
                        min(extent[2], ring[:, 1].min()), max(extent[3], ring[:, 1].max()),
                    ]  # fmt: skip
            ax.plot(
                *mean, "o", mfc="none", mec=color, ms=7, mew=1.5, label="mean", zorder=4, path_effects=halo
            )
            ax.plot(0.0, 0.0, "+", color="black", ms=12, mew=1.5, label="target", zorder=5)
            ax.grid(True, alpha=0.3)
            if r == rows - 1:
                ax.set_xlabel(f"final attitude error, {_AXES[c]} [rad]")
            if c == 0:
                ax.set_ylabel(f"{name}\nfinal rate ω_{_AXES[c]}(tf) [rad/s]", color=color)
            else:
                ax.set_ylabel(f"final rate ω_{_AXES[c]}(tf) [rad/s]")
            if r == 0:
                ax.set_title(f"body axis {_AXES[c]}", fontsize="medium")
    for setter, lo, hi in (
        (axes[0, 0].set_xlim, extent[0], extent[1]),
        (axes[0, 0].set_ylim, extent[2], extent[3]),
    ):
        pad = max(0.08 * (hi - lo), 1e-9)
        setter(lo - pad, hi + pad)
    for ax in axes.ravel():
        _readable_ticks(ax)
        ax.tick_params(labelbottom=True, labelleft=True)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize="small", loc="outside lower center", ncols=len(labels))
    J0 = np.diag(sc.J0)
    fig.suptitle(
        f"Rigid body, Monte Carlo n = {sc.trials}: {sc.nominal_plan.angle:.3g} rad slew about "
        f"({', '.join(f'{x:.2f}' for x in sc.nominal_plan.axis)}); "
        f"J0 diag ({', '.join(f'{x:g}' for x in J0)}) "
        f"kg·m² ± {100 * sc.inertia_spread:g} %; noise σ = {sc.attitude_noise_std:g} rad, "
        f"{sc.rate_noise_std:g} rad/s; RK4 h = {sc.step:g} s"
        + ("" if sc.transport_feedforward else "; no transport feedforward"),
        fontsize="medium",
    )
    if result.samples is None:
        fig.text(
            0.01, 0.005, f"scatter not kept ({sc.trials} trials): ellipses from the streamed statistics",
            fontsize="x-small", color="0.3",
        )  # fmt: skip
    return fig


def plot_time_response_rigid_body(result: SimulationResult, trials: int = 5, ax=None):
    """The rigid body's time response: attitude error angle to the target (rad), body rates (rad/s) and
    torques (N·m) against time, for a few trials, with the nominal plan (dashed black).

    ``result`` must hold trajectories (``simulate(..., trajectories=True)`` or :func:`ctrlkit.replay`). The
    error angle is ``Phi_BF(t) = 4 atan|sigma_BF|``, the plan's ``Phi_RF(t)``; rates and torques are drawn
    per body axis (x, y, z in :data:`AXIS_COLORS`), the plan's ``omega*_R`` and ``tau*`` beside them (the plan
    frame coincides with the body frame on the nominal flight). With ``ax`` (three axes) the curves go there.
    Returns the figure.
    """
    from ctrlkit.rigid_body.kinematics import mrp_error_angle, relative_mrp

    if result.trajectories is None:
        raise ValueError("this result has no trajectories: simulate it with trajectories=True, or replay it")
    fig, axes = _figure_axes(ax, 3, (7.5, 8))
    sc, t = result.scenario, result.time
    plan = sc.nominal_plan
    traj = result.trajectories
    sigma, omega, torque = traj["sigma_BN"], traj["omega_BN_B"], traj["torque"]
    target = np.asarray(sc.attitudef)
    shown = range(min(int(trials), sigma.shape[0]))
    numbers = result._trial_numbers()
    for i in shown:
        label = f"trial {int(numbers[i])}"
        axes[0].plot(t, mrp_error_angle(relative_mrp(sigma[i], target)), lw=0.9, alpha=0.8, label=label)
    axes[0].plot(t, mrp_error_angle(relative_mrp(plan.attitude(t), target)), "k--", lw=1.2, label="plan")
    alpha = 0.8 if len(shown) == 1 else 0.45
    for c, name in enumerate(_AXES):
        color = AXIS_COLORS[c]
        for n, i in enumerate(shown):
            axes[1].plot(
                t, omega[i, :, c], color=color, lw=0.8, alpha=alpha, label=f"ω_{name}" if n == 0 else None
            )
            axes[2].plot(
                t[:-1],
                torque[i, :, c],
                color=color,
                lw=0.8,
                alpha=alpha,
                label=f"τ_{name}" if n == 0 else None,
            )
        axes[1].plot(t, plan.rate(t)[:, c], "--", color="black", lw=1.0)
        axes[2].plot(t, plan.torque(t)[:, c], "--", color="black", lw=1.0)
    axes[0].set_ylabel("attitude error Φ_BF [rad]")
    axes[1].set_ylabel("body rate ω_BN_B [rad/s]")
    axes[2].set_ylabel("torque τ [N·m]")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        _readable_ticks(axis)
        axis.legend(fontsize="x-small", loc="upper right", ncols=2)
    axes[-1].set_xlabel("time t [s]")
    ff = "" if sc.transport_feedforward else ", no transport feedforward"
    axes[0].set_title(
        f"{result.method}: {len(shown)} of {result.trials} trials (dashed: the {sc.plan} plan{ff})",
        color=method_color(result.method),
    )
    return fig
