"""Stand-ins for the plant interface of ``PLANT_INTERFACE.md`` (``ctrlkit._plant`` on the engine branch).

The lead replaces these with ``ctrlkit._plant.Plant``, ``ctrlkit._plant.Run`` and the one-axis
``StepSizeWarning`` when the branches meet; the rigid body's code uses nothing beyond what is written here.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray


class StepSizeWarning(UserWarning):
    """The integration step is stable for every method but too coarse for the printed accuracy."""


@dataclass
class Run:
    """What integrating one controller over ``m`` trials produced (generic over plants)."""

    samples: NDArray[np.float64]  # (m, len(plant.metrics))
    diverged: NDArray[np.bool_]  # (m,)
    trajectories: dict[str, NDArray[np.float64]] | None = None


class Plant(abc.ABC):
    """One plant's side of the Monte Carlo: its scenario, draws, integrator, controllers and metrics."""

    name: ClassVar[str]
    scenario_type: ClassVar[type]
    metrics: ClassVar[tuple[str, ...]]
    methods: ClassVar[tuple[str, ...]]
    all_methods: ClassVar[tuple[str, ...]]

    @abc.abstractmethod
    def make_controller(self, method: Any, scenario: Any) -> Any: ...

    @abc.abstractmethod
    def draw_blocks(self, scenario: Any, blocks: Any, reuse: Any = None) -> Any: ...

    @abc.abstractmethod
    def integrate(self, controller: Any, scenario: Any, draws: Any, trajectories: bool = False) -> Run: ...

    @abc.abstractmethod
    def check_step(self, scenario: Any, controllers: Any) -> None: ...

    @abc.abstractmethod
    def divergence(self, scenario: Any) -> float: ...

    @abc.abstractmethod
    def trial_parameters(self, draws: Any) -> dict[str, NDArray[np.float64]]: ...
