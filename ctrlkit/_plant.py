"""What a plant brings to the one Monte Carlo machinery: the :class:`Plant` interface and its registry.

The machinery that is not about a plant (random-number blocks and their seeds, common random numbers across
methods, chunks and their executor, streaming statistics, progress, result objects and their exports,
replaying a trial) lives in ``_engine``, ``_stats``, ``simulate`` and ``montecarlo`` and knows no plant. Each
plant provides one object implementing :class:`Plant`: its scenario type, what it draws per block, its
integrator step, its controllers and its figures of merit. :func:`plant_for` finds the plant of a scenario.
"""

from __future__ import annotations

import abc
import importlib
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ctrlkit import _engine
from ctrlkit._engine import Run, StepSizeWarning
from ctrlkit._stats import METRICS
from ctrlkit.controllers import ALL_METHODS, METHODS, make_controller
from ctrlkit.scenario import Scenario

__all__ = ["DoubleIntegratorPlant", "Plant", "Run", "StepSizeWarning", "plant_for"]

Array = NDArray[np.float64]


class Plant(abc.ABC):
    """The interface of a plant (see ``PLANT_INTERFACE.md``); one instance per plant, stateless.

    Random numbers, for every plant: block ``b`` of :data:`ctrlkit._engine.RNG_BLOCK` trials draws from
    :func:`ctrlkit._engine.block_generator` ``(seed, b)``, first the per-trial dispersions, then the sensor
    noise step by step. Every per-trial computation of :meth:`integrate` must be elementwise over trials, so
    that a trial's result depends only on the scenario and its block.
    """

    #: The plant's name, the command line's ``--plant`` value.
    name: ClassVar[str]
    #: The type of scenario this plant simulates.
    scenario_type: ClassVar[type]
    #: Per-trial figures of merit (the columns of :attr:`Run.samples`); the first three are Table 3's rows.
    metrics: ClassVar[tuple[str, ...]]
    #: The paper's six methods, in table order.
    methods: ClassVar[tuple[str, ...]]
    #: Every method of the plant.
    all_methods: ClassVar[tuple[str, ...]]
    #: Names of the recorded trajectories (:attr:`Run.trajectories` keys); states have ``steps + 1``
    #: samples, inputs ``steps``.
    signals: ClassVar[tuple[str, ...]] = ()

    @abc.abstractmethod
    def make_controller(self, method: Any, scenario: Any) -> Any:
        """A method name or a controller instance -> the controller, configured by ``scenario``."""

    @abc.abstractmethod
    def draw_blocks(self, scenario: Any, blocks: Sequence[int], reuse: Any = None) -> Any:
        """The plant's draws for consecutive random-number blocks, side by side along the trial axis;
        ``reuse`` is an earlier result whose arrays may be overwritten when the shapes agree."""

    @abc.abstractmethod
    def integrate(self, controller: Any, scenario: Any, draws: Any, trajectories: bool = False) -> Run:
        """Integrate ``controller`` over every trial of ``draws``."""

    @abc.abstractmethod
    def check_step(self, scenario: Any, controllers: Sequence[Any]) -> None:
        """Raise ``ValueError`` when the integration step cannot resolve a controller's loop; warn
        (``StepSizeWarning``) when it is stable but too coarse for the tables' digits."""

    @abc.abstractmethod
    def divergence(self, scenario: Any) -> float:
        """The manoeuvre's own scale: states beyond a large multiple of it are marked diverged."""

    def prepare(self) -> None:  # noqa: B027 - an optional hook, empty by default
        """One-off work of a process before its first timed integration (loading compiled code), so that a
        method's measured burden is its own; the default does nothing."""

    @abc.abstractmethod
    def trial_parameters(self, draws: Any) -> dict[str, Array]:
        """Per-trial dispersions of ``draws`` (trials first), e.g. ``{"inertia": (m,)}``."""


class DoubleIntegratorPlant(Plant):
    """The paper's double integrator ``I*theta'' = tau`` (DESIGN.md), on :class:`ctrlkit.Scenario`.

    Examples
    --------
    >>> plant = plant_for(Scenario(trials=4))
    >>> plant.name, plant.metrics[0]
    ('double-integrator', 'final_state_error')
    >>> sc = Scenario(trials=4, noise_std=0.0)
    >>> run = plant.integrate(plant.make_controller("open_loop", sc), sc, plant.draw_blocks(sc, [0]))
    >>> run.samples.shape, bool(run.diverged.any())
    ((4, 3), False)
    """

    name = "double-integrator"
    scenario_type = Scenario
    metrics = METRICS
    methods = METHODS
    all_methods = ALL_METHODS
    signals = ("theta", "omega", "torque")

    def make_controller(self, method, scenario):
        return make_controller(method, scenario)

    def draw_blocks(self, scenario, blocks, reuse=None):
        return _engine.draw_blocks(scenario, blocks, reuse)

    def integrate(self, controller, scenario, draws, trajectories=False):
        return _engine.integrate(controller, scenario, draws, trajectories)

    def check_step(self, scenario, controllers):
        _engine.check_step(scenario, controllers)

    def divergence(self, scenario):
        return _engine.divergence_scale(scenario)

    def trial_parameters(self, draws):
        params = {"inertia": draws.inertia}
        if draws.disturbance is not None:  # issue 14's per-trial dispersions, trials first
            params["disturbance"] = draws.disturbance
        if draws.bias is not None:
            params["sensor_bias"] = draws.bias.T
        return params

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


#: The double integrator's plant object.
DOUBLE_INTEGRATOR = DoubleIntegratorPlant()

#: Modules holding a ``PLANT`` object, imported only when a scenario of an unknown type comes by (so that
#: ``import ctrlkit`` stays light).
_LAZY_PLANTS = ("ctrlkit.rigid_body.engine",)


def plant_for(scenario: Any) -> Plant:
    """The plant that simulates ``scenario``, by its type: :class:`ctrlkit.Scenario` -> the double
    integrator; ``RigidBodyScenario`` -> the rigid body (imported on first use).

    Examples
    --------
    >>> plant_for(Scenario()).name
    'double-integrator'
    """
    if isinstance(scenario, Scenario):
        return DOUBLE_INTEGRATOR
    names = ["Scenario"]
    for module in _LAZY_PLANTS:
        try:
            plant = importlib.import_module(module).PLANT
        except ModuleNotFoundError as exc:
            if exc.name is not None and module.startswith(exc.name):  # that plant is not installed
                continue
            raise
        if isinstance(scenario, plant.scenario_type):
            return plant
        names.append(plant.scenario_type.__name__)
    raise TypeError(f"scenario must be a {' or '.join(names)}, got {type(scenario).__name__}")
