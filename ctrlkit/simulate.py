"""Simulate one control method over many trials: :func:`simulate` and its :class:`SimulationResult`."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ctrlkit import _engine
from ctrlkit._stats import Accumulator, MethodStatistics, block_accumulators
from ctrlkit.controllers import Controller, make_controller
from ctrlkit.scenario import Scenario

if TYPE_CHECKING:
    import matplotlib.axes

__all__ = ["DivergenceWarning", "SimulationResult", "simulate"]

Array = NDArray[np.float64]


class DivergenceWarning(RuntimeWarning):
    """Some trials diverged; they are counted in the result and left out of its statistics."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """The outcome of :func:`simulate`: per-trial figures of merit and, on request, trajectories.

    Attributes
    ----------
    method : str
        The controller's name.
    scenario : Scenario
        The setting simulated.
    time : ndarray, shape (steps + 1,)
        The time grid ``t_k = t0 + k*h``.
    inertia : ndarray, shape (trials,)
        Each trial's true inertia.
    final_state_error, final_rate_error, cost : ndarray, shape (trials,)
        ``theta(tf) - thetaf``, ``omega(tf) - omegaf`` (true values, before the sensors) and
        ``J = 1/2 integral(tau^2)``.
    diverged : ndarray of bool, shape (trials,)
        Trials whose state left every sensible bound; excluded from :meth:`statistics`.
    theta, omega : ndarray, shape (trials, steps + 1), or None
        True angle and rate on ``time``; only with ``trajectories=True``.
    torque : ndarray, shape (trials, steps), or None
        The torque at each step's start ``time[:-1]``; only with ``trajectories=True``.
    """

    method: str
    scenario: Scenario
    time: Array
    inertia: Array
    final_state_error: Array
    final_rate_error: Array
    cost: Array
    diverged: NDArray[np.bool_]
    theta: Array | None = field(default=None, repr=False)
    omega: Array | None = field(default=None, repr=False)
    torque: Array | None = field(default=None, repr=False)

    def statistics(self) -> MethodStatistics:
        """Mean and standard deviation (ddof = 1) of each figure of merit over the trials that did not
        diverge, merged block by block (the same numbers :func:`ctrlkit.compare` reports)."""
        samples = np.column_stack([self.final_state_error, self.final_rate_error, self.cost])
        acc = Accumulator.empty(3)
        for block in block_accumulators(samples, self.diverged, _engine.block_sizes(self.scenario.trials)):
            acc = acc.merge(block)
        return MethodStatistics.from_accumulator(self.method, acc)

    def to_pandas(self):
        """One row per trial: inertia, the figures of merit and the divergence flag (``pandas`` extra)."""
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas needs pandas: python -m pip install 'ctrlkit[pandas]'") from None
        return pd.DataFrame(
            {
                "inertia": self.inertia,
                "final_state_error": self.final_state_error,
                "final_rate_error": self.final_rate_error,
                "cost": self.cost,
                "diverged": self.diverged,
            }
        ).rename_axis("trial")

    def plot(self, trials: int = 5, ax: matplotlib.axes.Axes | None = None):
        """The time response: the nominal plan or response, and ``trials`` of the simulated trials.

        Needs ``trajectories=True``. Returns the matplotlib figure.
        """
        from ctrlkit.plotting import plot_time_response

        return plot_time_response(self, trials=trials, ax=ax)


def simulate(
    method: str | Controller,
    scenario: Scenario | None = None,
    *,
    trajectories: bool = False,
    chunk_blocks: int = 16,
) -> SimulationResult:
    """Simulate a control method over ``scenario.trials`` vehicles with fixed-step RK4.

    Parameters
    ----------
    method : str or Controller
        A name from :data:`ctrlkit.ALL_METHODS` (configured by the scenario) or a controller instance.
    scenario : Scenario, optional
        The setting; the paper's by default.
    trajectories : bool, default False
        Also keep every trial's theta, omega and torque over time. A plain run never holds
        (trials x steps) arrays.
    chunk_blocks : int, default 16
        Random-number blocks (of 1024 trials) integrated at once; it changes memory use and speed, never the
        result.

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> res = simulate("pv", Scenario(trials=100))
    >>> res.cost.shape
    (100,)
    >>> st = res.statistics()
    >>> bool(200 < st.cost.mean < 270)  # the paper: 236.72 over 1000 trials
    True
    """
    scenario = Scenario() if scenario is None else scenario
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    controller = make_controller(method, scenario)
    chunks = _engine.chunk_ranges(scenario.trials, chunk_blocks)
    runs, inertias = [], []
    for blocks in chunks:
        draws = _engine.draw_blocks(scenario, blocks)
        runs.append(_engine.integrate(controller, scenario, draws, trajectories))
        inertias.append(draws.inertia)

    def cat(name):
        parts = [getattr(r, name) for r in runs]
        return None if parts[0] is None else np.concatenate(parts)

    result = SimulationResult(
        method=controller.name,
        scenario=scenario,
        time=scenario.start_time + scenario.step * np.arange(scenario.steps + 1),
        inertia=np.concatenate(inertias),
        final_state_error=cat("final_state_error"),
        final_rate_error=cat("final_rate_error"),
        cost=cat("cost"),
        diverged=cat("diverged"),
        theta=cat("theta"),
        omega=cat("omega"),
        torque=cat("torque"),
    )
    warn_diverged(controller.name, int(result.diverged.sum()), scenario.trials)
    return result


def warn_diverged(method: str, count: int, trials: int) -> None:
    """Warn, once per method, that some trials diverged."""
    if count:
        warnings.warn(
            f"{count} of {trials} trials of {method!r} diverged (|theta| > {_engine.DIVERGENCE_LIMIT:g} or "
            "not finite); they are counted in the result and left out of its statistics",
            DivergenceWarning,
            stacklevel=3,
        )
