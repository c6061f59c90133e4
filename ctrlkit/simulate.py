"""Simulate one control method over many trials, for any plant: :func:`simulate`, :func:`replay` and their
:class:`SimulationResult`."""

from __future__ import annotations

import functools
import math
import numbers
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ctrlkit import _engine
from ctrlkit._plant import Plant, plant_for
from ctrlkit._stats import Accumulator, MethodStatistics, block_accumulators
from ctrlkit.controllers import Controller
from ctrlkit.scenario import Scenario

if TYPE_CHECKING:
    import control
    import matplotlib.axes

__all__ = ["DivergenceWarning", "SimulationResult", "replay", "simulate"]

Array = NDArray[np.float64]


class DivergenceWarning(RuntimeWarning):
    """Some trials diverged; they are counted in the result and left out of its statistics."""


@dataclass(frozen=True, eq=False, repr=False)
class SimulationResult:
    """The outcome of :func:`simulate` (or :func:`replay`): per-trial figures of merit and, on request,
    trajectories, for any plant.

    Every figure of merit, trial parameter and recorded signal is also an attribute: for the double
    integrator ``res.final_state_error``, ``res.final_rate_error``, ``res.cost`` (shape (trials,)),
    ``res.inertia`` (trials,), and with ``trajectories=True`` ``res.theta``, ``res.omega``
    (trials, steps + 1) and ``res.torque`` (trials, steps), the torque at each step's start (None without).

    Attributes
    ----------
    method : str
        The controller's name.
    scenario : Scenario or RigidBodyScenario
        The setting simulated.
    time : ndarray, shape (steps + 1,)
        The time grid ``t_k = t0 + k*h``.
    samples : ndarray, shape (trials, len(metrics))
        The per-trial figures of merit, columns in ``metrics`` order (true values, before the sensors).
    diverged : ndarray of bool, shape (trials,)
        Trials whose state left the manoeuvre's scale; excluded from :attr:`statistics`.
    metrics : tuple of str
        The plant's figures of merit.
    parameters : dict of str to ndarray
        Each trial's dispersions (the double integrator: ``{"inertia": (trials,)}``).
    trajectories : dict of str to ndarray, or None
        The recorded signals, trials first; only with ``trajectories=True``.
    signals : tuple of str
        The names the plant records (attributes that are None without trajectories).
    trial_numbers : ndarray of int, shape (trials,)
        Each row's trial number in the full run: ``arange(trials)``, or the replayed trial.
    """

    method: str
    scenario: Any
    time: Array
    samples: Array
    diverged: NDArray[np.bool_]
    metrics: tuple[str, ...]
    parameters: dict[str, Array] = field(default_factory=dict)
    trajectories: dict[str, Array] | None = None
    signals: tuple[str, ...] = ()
    trial_numbers: NDArray[np.int64] | None = None

    def __getattr__(self, name: str) -> Any:
        # only called when ordinary lookup fails: the metrics, parameters and signals as attributes;
        # never for private names (copy and pickle probe those before __dict__ is filled)
        if not name.startswith("_"):
            d = self.__dict__
            if name in d.get("metrics", ()):
                return d["samples"][:, d["metrics"].index(name)]
            if name in d.get("parameters", {}):
                return d["parameters"][name]
            if name in d.get("signals", ()):
                recorded = d.get("trajectories")
                return None if recorded is None else recorded[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __repr__(self) -> str:
        kept = "with" if self.trajectories is not None else "without"
        return (
            f"<SimulationResult {self.method!r}: {self.samples.shape[0]} trials, "
            f"{int(self.diverged.sum())} diverged, {kept} trajectories>"
        )

    @property
    def trials(self) -> int:
        """Number of rows (trials) held."""
        return self.samples.shape[0]

    @functools.cached_property
    def statistics(self) -> MethodStatistics:
        """Mean and standard deviation (ddof = 1) of each figure of merit over the trials that did not
        diverge, merged block by block (the same numbers :func:`ctrlkit.compare` reports).

        An attribute, as on :class:`ctrlkit.ComparisonResult`; ``res.statistics()`` also still works."""
        acc = Accumulator.empty(len(self.metrics))
        for block in block_accumulators(self.samples, self.diverged, self._block_sizes()):
            acc = acc.merge(block)
        return MethodStatistics.from_accumulator(self.method, acc, self.metrics)

    def _block_sizes(self) -> list[int]:
        if self.trial_numbers is None:
            return _engine.block_sizes(self.samples.shape[0])
        blocks = np.asarray(self.trial_numbers) // _engine.RNG_BLOCK
        cuts = np.flatnonzero(np.diff(blocks)) + 1
        return np.diff(np.concatenate([[0], cuts, [blocks.size]])).tolist()

    def to_pandas(self):
        """One row per trial: the trial parameters, the figures of merit and the divergence flag (needs the
        ``pandas`` extra). A parameter with several numbers per trial gets one column per entry."""
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas needs pandas: python -m pip install 'ctrlkit[pandas]'") from None
        columns: dict[str, Any] = {}
        for name, values in self.parameters.items():
            columns.update(_columns(name, np.asarray(values)))
        for i, name in enumerate(self.metrics):
            columns[name] = self.samples[:, i]
        columns["diverged"] = self.diverged
        index = pd.Index(self._trial_numbers(), name="trial")
        return pd.DataFrame(columns, index=index)

    def _trial_numbers(self) -> NDArray[np.int64]:
        if self.trial_numbers is None:
            return np.arange(self.samples.shape[0])
        return np.asarray(self.trial_numbers)

    def to_time_response(self, trial: int = 0) -> control.TimeResponseData:
        """One trial as a python-control :class:`control.TimeResponseData` with named signals.

        Needs ``trajectories=True`` (or a :func:`replay`). ``trial`` is the row (0 for a replay). The
        states are the recorded states (their labels the signal names, one per component, e.g. ``theta``,
        ``omega``, or ``sigma_BN[0]``...); the outputs are the states; the inputs are the recorded inputs
        (``torque``), sampled at each step's start, with NaN at the final time where none is applied.

        Examples
        --------
        >>> res = simulate("pv", Scenario(trials=3), trajectories=True)
        >>> resp = res.to_time_response(trial=1)
        >>> resp.state_labels, resp.input_labels
        (['theta', 'omega'], ['torque'])
        >>> bool((resp.states[0] == res.theta[1]).all())
        True
        """
        import control

        if self.trajectories is None:
            raise ValueError(
                "to_time_response needs the trajectories: simulate(..., trajectories=True) or replay(...)"
            )
        rows = self.samples.shape[0]
        if isinstance(trial, bool) or not isinstance(trial, numbers.Integral) or not 0 <= trial < rows:
            raise ValueError(f"trial must be an integer in [0, {rows}), got {trial!r}")
        n = self.time.size
        states, state_labels, inputs, input_labels = [], [], [], []
        for name, values in self.trajectories.items():
            x = np.asarray(values[trial]).reshape(values.shape[1], -1).T
            labels = [name] if x.shape[0] == 1 else [f"{name}[{i}]" for i in range(x.shape[0])]
            if values.shape[1] == n:
                states.append(x)
                state_labels += labels
            else:  # an input, applied over each step from its start: nothing applied at the final time
                inputs.append(np.concatenate([x, np.full((x.shape[0], n - x.shape[1]), np.nan)], axis=1))
                input_labels += labels
        x = np.concatenate(states)
        u = np.concatenate(inputs) if inputs else np.zeros((0, n))
        params = {k: np.asarray(v[trial]) for k, v in self.parameters.items()}
        number = int(self._trial_numbers()[trial])
        return control.TimeResponseData(
            self.time,
            x,
            states=x,
            inputs=u,
            output_labels=state_labels,
            state_labels=state_labels,
            input_labels=input_labels,
            title=f"{self.method}, trial {number}",
            sysname=self.method,
            params={k: (v.item() if v.ndim == 0 else v) for k, v in params.items()},
            issiso=False,
        )

    def plot(self, trials: int = 5, ax: matplotlib.axes.Axes | None = None):
        """The time response: the nominal plan or response, and ``trials`` of the simulated trials.

        Needs ``trajectories=True`` (or a :func:`replay`). For the rigid body: the attitude error angle to
        the target, the body rates and the torques, with the plan
        (:func:`ctrlkit.plotting.plot_time_response_rigid_body`). Returns the matplotlib figure.
        """
        from ctrlkit.plotting import plot_time_response

        return plot_time_response(self, trials=trials, ax=ax)


def _columns(name: str, values: NDArray) -> dict[str, NDArray]:
    if values.ndim == 1:
        return {name: values}
    flat = values.reshape(values.shape[0], -1)
    index = np.ndindex(*values.shape[1:])
    return {f"{name}_{''.join(map(str, i))}": flat[:, j] for j, i in enumerate(index)}


def simulate(
    method: str | Controller,
    scenario: Any = None,
    *,
    trajectories: bool = False,
    chunk_blocks: int = 16,
) -> SimulationResult:
    """Simulate a control method over ``scenario.trials`` trials with fixed-step RK4, for any plant.

    Parameters
    ----------
    method : str or Controller
        A method name of the scenario's plant (for the double integrator, :data:`ctrlkit.ALL_METHODS`),
        configured by the scenario, or a controller instance.
    scenario : Scenario or RigidBodyScenario, optional
        The setting; the paper's :class:`Scenario` by default. Its type chooses the plant.
    trajectories : bool, default False
        Also keep every trial's recorded signals over time (the double integrator: theta, omega and
        torque). A plain run never holds (trials x steps) arrays.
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
    >>> st = res.statistics
    >>> bool(200 < st.cost.mean < 270)  # the paper: 236.72 over 1000 trials
    True
    """
    scenario, plant = _resolve(scenario)
    controller = plant.make_controller(method, scenario)
    plant.check_step(scenario, [controller])
    runs, parameters = [], []
    for blocks in _engine.chunk_ranges(scenario.trials, chunk_blocks):
        draws = plant.draw_blocks(scenario, blocks)
        runs.append(plant.integrate(controller, scenario, draws, trajectories))
        parameters.append(plant.trial_parameters(draws))
    result = _result(plant, controller, scenario, runs, parameters, None)
    warn_diverged(controller.name, int(result.diverged.sum()), scenario.trials, plant.divergence(scenario))
    return result


def replay(method: str | Controller, scenario: Any = None, trial: int = 0) -> SimulationResult:
    """The full trajectory of one trial, exactly as it flew in ``simulate(method, scenario)`` or
    ``compare(..., scenario)``: its whole random-number block is drawn and integrated, that trial kept.

    Parameters
    ----------
    method : str or Controller
        As for :func:`simulate`.
    scenario : Scenario or RigidBodyScenario, optional
        The run's setting (its seed chooses the draws); the paper's by default.
    trial : int, default 0
        The trial's number in the run, in ``[0, scenario.trials)``, e.g. an outlier of Figure 2.

    Returns
    -------
    SimulationResult
        One row, with its trajectories; ``trial_numbers`` holds ``trial``.

    Examples
    --------
    >>> sc = Scenario(trials=2000)
    >>> one = replay("rtoc", sc, trial=1500)
    >>> bool(one.cost[0] == simulate("rtoc", sc).cost[1500])
    True
    """
    scenario, plant = _resolve(scenario)
    if isinstance(trial, bool) or not isinstance(trial, numbers.Integral) or not 0 <= trial < scenario.trials:
        raise ValueError(
            f"trial must be an integer in [0, {scenario.trials}) (the scenario's trials), got {trial!r}"
        )
    trial = int(trial)
    controller = plant.make_controller(method, scenario)
    plant.check_step(scenario, [controller])
    block = trial // _engine.RNG_BLOCK
    draws = plant.draw_blocks(scenario, [block])
    run = plant.integrate(controller, scenario, draws, True)
    row = slice(trial - block * _engine.RNG_BLOCK, trial - block * _engine.RNG_BLOCK + 1)
    one = _engine.Run(run.samples[row], run.diverged[row], {k: x[row] for k, x in run.trajectories.items()})
    params = {k: np.asarray(x)[row] for k, x in plant.trial_parameters(draws).items()}
    return _result(plant, controller, scenario, [one], [params], np.array([trial]))


def _resolve(scenario: Any) -> tuple[Any, Plant]:
    scenario = Scenario() if scenario is None else scenario
    return scenario, plant_for(scenario)


def _result(plant, controller, scenario, runs, parameters, trial_numbers) -> SimulationResult:
    def cat(parts):
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    recorded = None
    if runs[0].trajectories is not None:
        recorded = {k: cat([r.trajectories[k] for r in runs]) for k in runs[0].trajectories}
    return SimulationResult(
        method=controller.name,
        scenario=scenario,
        time=scenario.start_time + scenario.step * np.arange(scenario.steps + 1),
        samples=cat([r.samples for r in runs]),
        diverged=cat([r.diverged for r in runs]),
        metrics=tuple(plant.metrics),
        parameters={k: cat([p[k] for p in parameters]) for k in parameters[0]},
        trajectories=recorded,
        signals=tuple(plant.signals),
        trial_numbers=trial_numbers,
    )


def warn_diverged(method: str, count: int, trials: int, scale: float = math.nan) -> None:
    """Warn, once per method, that some trials diverged (``scale``: the plant's :meth:`Plant.divergence`)."""
    if count:
        bound = (
            f"beyond {_engine.DIVERGENCE_FACTOR:g} times the manoeuvre's scale ({scale:.3g})"
            if math.isfinite(scale)
            else "out of bounds"
        )
        warnings.warn(
            f"{count} of {trials} trials of {method!r} diverged (final state {bound}, or not finite); "
            "they are counted in the result and left out of its statistics",
            DivergenceWarning,
            stacklevel=_engine.user_stacklevel(),
        )
