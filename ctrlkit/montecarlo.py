"""The Monte Carlo comparison of control methods: :func:`compare` and its :class:`ComparisonResult`.

Common random numbers: every method of one comparison flies the same vehicles (the same inertia draws) through
the same sensor noise. The comparison is fair, and differences between methods have less variance than with
independent draws. Results depend only on the scenario: the same seed gives bitwise-identical statistics,
whatever the chunk size or the number of worker processes (see ``ctrlkit._engine``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ctrlkit import _engine, _io
from ctrlkit import _validation as v
from ctrlkit._stats import METRICS, Accumulator, MethodStatistics, block_accumulators
from ctrlkit.controllers import ALL_METHODS, METHODS, Controller, make_controller
from ctrlkit.optimal import RTOC_SOLVERS
from ctrlkit.scenario import Scenario
from ctrlkit.simulate import warn_diverged

__all__ = ["ComparisonResult", "compare", "compare_rtoc_solvers", "sweep"]

#: Per-trial final states are kept for the scatter of Figure 2 up to this many trials; beyond it only the
#: statistics (and covariance ellipses) are.
KEEP_SAMPLES_UP_TO = 200_000
#: Runs with at least this many trials use every core by default.
PARALLEL_FROM = 50_000

#: Row labels of the paper's Table 3, in its order.
TABLE_ROWS = (
    ("final_state_error", "mean", "mean final state error"),
    ("final_state_error", "std", "std final state error"),
    ("final_rate_error", "mean", "mean final rate error"),
    ("final_rate_error", "std", "std final rate error"),
    ("cost", "mean", "mean cost J"),
    ("cost", "std", "std cost J"),
)


@dataclass(frozen=True, eq=False)
class ComparisonResult:
    """The outcome of :func:`compare`.

    Attributes
    ----------
    scenario : Scenario
        The setting every method ran in.
    statistics : dict of str to MethodStatistics
        Per method: mean and standard deviation (ddof = 1) of the final state error, final rate error and
        cost, over the trials that did not diverge.
    samples : dict of str to ndarray (trials, 3), or None
        Per-trial (final state error, final rate error, cost), kept for up to 200,000 trials.
    elapsed : float
        Wall time of the run, in seconds.
    burden_us : dict of str to float
        Computational burden, measured: each method's integration time per trial and step (four control
        evaluations and an RK4 step), in microseconds, summed over workers. A timing, so it differs from run
        to run; :meth:`to_dict` leaves it out unless asked, so that the JSON is bitwise reproducible.
    """

    scenario: Scenario
    statistics: dict[str, MethodStatistics]
    samples: dict[str, NDArray[np.float64]] | None = field(default=None, repr=False)
    elapsed: float = field(default=0.0, repr=False)
    burden_us: dict[str, float] = field(default_factory=dict, repr=False)

    @property
    def methods(self) -> tuple[str, ...]:
        """The methods' labels, in the order they were given."""
        return tuple(self.statistics)

    def to_dict(self, burden: bool = False) -> dict[str, Any]:
        """``{"scenario": {...every knob, gains included}, "methods": {name: {metric: {mean, std}}}}``.

        Each method also carries ``"trials"`` (counted) and ``"diverged"`` (left out); with ``burden=True``
        also ``"burden_us"``, the measured computational burden (see :attr:`burden_us`).
        """
        methods = {}
        for name, st in self.statistics.items():
            methods[name] = {**st.to_dict(), "trials": st.trials, "diverged": st.diverged}
            if burden:
                methods[name]["burden_us"] = self.burden_us.get(name, math.nan)
        return {"scenario": self.scenario.to_dict(), "methods": methods}

    def to_json(self, path: str | os.PathLike | None = None, burden: bool = False) -> str:
        """The :meth:`to_dict` document as JSON; written atomically to ``path`` when given."""
        text = json.dumps(self.to_dict(burden=burden), indent=2, allow_nan=True) + "\n"
        if path is not None:
            _io.write_text(_io.check_writable("path", path), text)
        return text

    def to_csv(self, path: str | os.PathLike | None = None) -> str:
        """One row per method: ``method, <metric>_mean, <metric>_std, ..., trials, diverged``."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(
            ["method", *(f"{m}_{s}" for m in METRICS for s in ("mean", "std")), "trials", "diverged"]
        )
        for name, st in self.statistics.items():
            values = [repr(float(getattr(st[m], s))) for m in METRICS for s in ("mean", "std")]
            writer.writerow([name, *values, st.trials, st.diverged])
        if path is not None:
            _io.write_text(_io.check_writable("path", path), buf.getvalue())
        return buf.getvalue()

    def to_pandas(self):
        """The statistics as a pandas DataFrame, one row per method (needs the ``pandas`` extra)."""
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas needs pandas: python -m pip install 'ctrlkit[pandas]'") from None
        frame = pd.read_csv(io.StringIO(self.to_csv()), index_col="method")
        return frame

    def table(self, digits: int = 4) -> str:
        """The figures of merit laid out like the paper's Table 3: rows of merit, one column per method."""
        width = max(12, *(len(n) for n in self.methods)) + 2
        head = "figure of merit".ljust(24) + "".join(n.rjust(width) for n in self.methods)
        lines = [head, "-" * len(head)]
        for metric, stat, label in TABLE_ROWS:
            cells = [f"{getattr(self.statistics[n][metric], stat):.{digits}g}" for n in self.methods]
            lines.append(label.ljust(24) + "".join(c.rjust(width) for c in cells))

        def row(label, cells):
            lines.append(label.ljust(24) + "".join(str(c).rjust(width) for c in cells))

        row("trials", [self.statistics[n].trials for n in self.methods])
        diverged = [self.statistics[n].diverged for n in self.methods]
        if any(diverged):
            row("diverged", diverged)
        if self.burden_us:
            row("burden [µs/trial-step]", [f"{self.burden_us.get(n, math.nan):.3g}" for n in self.methods])
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()

    def plot(self, fig=None):
        """The paper's Figure 2: final state against final rate, with 1, 2 and 3 sigma ellipses."""
        from ctrlkit.plotting import plot_final_states

        return plot_final_states(self, fig=fig)


def compare(
    methods: Sequence[str | Controller] | Mapping[str, str | Controller] | str = METHODS,
    scenario: Scenario | None = None,
    *,
    workers: int | None = None,
    chunk_blocks: int = 16,
    progress: bool | None = None,
    keep_samples: bool | None = None,
) -> ComparisonResult:
    """Run several methods on the same Monte Carlo draws and gather their figures of merit.

    Parameters
    ----------
    methods : sequence or mapping, default the paper's six
        Method names (see :data:`ctrlkit.ALL_METHODS`), ``"all"``, controller instances, or a mapping from
        labels to either.
    scenario : Scenario, optional
        The setting; the paper's by default.
    workers : int, optional
        Worker processes. Default: every core for runs of 50,000 trials or more, one below. The result
        does not depend on it.
    chunk_blocks : int, default 16
        Random-number blocks (of 1024 trials) simulated at once; memory and speed only.
    progress : bool, optional
        Show a progress bar on stderr. Default: when stderr is a terminal; it appears only for runs
        longer than about a second.
    keep_samples : bool, optional
        Keep per-trial results for Figure 2's scatter. Default: up to 200,000 trials.

    Returns
    -------
    ComparisonResult

    Examples
    --------
    >>> res = compare(["pv", "cli_patch"], Scenario(trials=200))
    >>> res.methods
    ('pv', 'cli_patch')
    >>> round(res.statistics["cli_patch"].cost.mean)  # the paper: 6.6956
    7
    """
    scenario = Scenario() if scenario is None else scenario
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    controllers = _controllers(methods, scenario)
    keep = scenario.trials <= KEEP_SAMPLES_UP_TO if keep_samples is None else bool(keep_samples)
    chunks = _engine.chunk_ranges(scenario.trials, chunk_blocks)
    workers = _workers(workers, scenario.trials, len(chunks))
    show = sys.stderr.isatty() if progress is None else bool(progress)

    start = time.perf_counter()
    outputs = _run_chunks(scenario, controllers, chunks, keep, workers, show)
    statistics, samples, burden = {}, {} if keep else None, {}
    for label in controllers:
        acc = Accumulator.empty(len(METRICS))
        for out in outputs:
            for block_acc in out[label][0]:
                acc = acc.merge(block_acc)
        seconds = sum(out[label][2] for out in outputs)
        burden[label] = 1e6 * seconds / (scenario.trials * scenario.steps)
        statistics[label] = MethodStatistics.from_accumulator(label, acc)
        warn_diverged(label, acc.excluded, scenario.trials)
        if keep:
            samples[label] = np.concatenate([out[label][1] for out in outputs])
    return ComparisonResult(scenario, statistics, samples, time.perf_counter() - start, burden)


def compare_rtoc_solvers(scenario: Scenario | None = None, **kwargs) -> ComparisonResult:
    """The paper's Table 2: RTOC's figures of merit under each solver, on the same Monte Carlo draws.

    Columns are labelled ``rtoc[pinv]``, ``rtoc[solve]``, ``rtoc[lstsq]`` and ``rtoc[analytic]``. Keyword
    arguments go to :func:`compare`.
    """
    scenario = Scenario() if scenario is None else scenario
    methods = {f"rtoc[{s}]": make_controller("rtoc", scenario.replace(rtoc_solver=s)) for s in RTOC_SOLVERS}
    return compare(methods, scenario, **kwargs)


def sweep(
    parameter: str, values: Sequence[Any], methods=METHODS, scenario: Scenario | None = None, **kwargs
) -> dict[Any, ComparisonResult]:
    """Run :func:`compare` once per value of one scenario field, e.g. ``sweep("noise_std", [0, 0.01])``.

    Every run keeps the scenario's seed, so the same vehicles are flown at every value. Keyword arguments go
    to :func:`compare`.

    Examples
    --------
    >>> runs = sweep("noise_std", [0.0, 0.02], ["pv"], Scenario(trials=50))
    >>> sorted(runs)
    [0.0, 0.02]
    """
    scenario = Scenario() if scenario is None else scenario
    if parameter not in Scenario.__dataclass_fields__:
        raise ValueError(f"parameter must be a Scenario field, got {parameter!r}")
    kwargs.setdefault("progress", False)
    return {value: compare(methods, scenario.replace(**{parameter: value}), **kwargs) for value in values}


def _controllers(methods, scenario: Scenario) -> dict[str, Controller]:
    if isinstance(methods, str):
        methods = ALL_METHODS if methods == "all" else [methods]
    if isinstance(methods, Mapping):
        items = list(methods.items())
    else:
        items = [(m.name if isinstance(m, Controller) else m, m) for m in methods]
    if not items:
        raise ValueError("methods is empty; give at least one method, e.g. 'pv'")
    labels = [label for label, _ in items]
    if len(set(labels)) != len(labels):
        raise ValueError(f"methods has repeated labels: {labels}; use a mapping to label them apart")
    return {label: make_controller(m, scenario) for label, m in items}


def _workers(workers: int | None, trials: int, nchunks: int) -> int:
    if workers is None:
        workers = (os.cpu_count() or 1) if trials >= PARALLEL_FROM else 1
    return min(v.integer("workers", workers, 1), nchunks)


def _run_chunk(scenario: Scenario, controllers: dict[str, Controller], blocks: range, keep: bool):
    """Integrate every controller on one chunk's draws; per-block accumulators (and samples) per label."""
    draws = _engine.draw_blocks(scenario, blocks, reuse=getattr(_SCRATCH, "draws", None))
    _SCRATCH.draws = draws
    sizes = _engine.block_sizes(scenario.trials)
    out = {}
    for label, ctrl in controllers.items():
        start = time.perf_counter()
        run = _engine.integrate(ctrl, scenario, draws)
        seconds = time.perf_counter() - start
        samples = np.column_stack([run.final_state_error, run.final_rate_error, run.cost])
        accs = block_accumulators(samples, run.diverged, [sizes[b] for b in blocks])
        out[label] = (accs, samples if keep else None, seconds)
    return out


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the parent, which cancels the run."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


# The last chunk's draws, per thread of each process: the next chunk of the same size draws into them
# (warm memory); thread-local, so that comparisons run from several threads never share a buffer.
_SCRATCH = threading.local()


def _run_chunks(scenario, controllers, chunks, keep, workers, show):
    from tqdm import tqdm

    bar = tqdm(
        total=scenario.trials,
        unit="trial",
        desc=f"{len(controllers)} methods",
        disable=not show,
        delay=1.0,  # only runs longer than about a second show a bar
        file=sys.stderr,
        leave=False,
    )
    sizes = _engine.block_sizes(scenario.trials)
    outputs = []
    try:
        if workers == 1:
            for blocks in chunks:
                outputs.append(_run_chunk(scenario, controllers, blocks, keep))
                bar.update(sum(sizes[b] for b in blocks))
        else:
            pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupts)
            futures = []
            try:
                futures = [pool.submit(_run_chunk, scenario, controllers, b, keep) for b in chunks]
                for blocks, fut in zip(chunks, futures, strict=True):
                    outputs.append(fut.result())  # in chunk order: the merge order is fixed
                    bar.update(sum(sizes[b] for b in blocks))
            except BaseException:
                # Ctrl-C or a failure: cancel the queued chunks here (the pool's own cancel_futures needs the
                # pool object alive, which a caught exception does not guarantee); the running ones end in
                # well under a second
                for fut in futures:
                    fut.cancel()
                pool.shutdown(wait=False, cancel_futures=True)
                raise
            pool.shutdown()
    finally:
        bar.close()
    return outputs
