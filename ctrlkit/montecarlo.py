"""The Monte Carlo comparison of control methods, for any plant: :func:`compare`, :func:`sweep` and their
:class:`ComparisonResult`.

Common random numbers: every method of one comparison flies the same vehicles (the same inertia draws) through
the same sensor noise. The comparison is fair, and differences between methods have less variance than with
independent draws. Results depend only on the scenario: the same seed gives bitwise-identical statistics,
whatever the chunk size, the executor or the number of workers (see ``ctrlkit._engine``).

Execution: the trials fall into chunks of whole random-number blocks; a task is one chunk of one scenario,
for every method. Tasks run inline (one worker), on a local process pool, or on any
:class:`concurrent.futures.Executor` (e.g. Dask's ``Client.get_executor()``): each worker draws its own
blocks from the seed, so only the scenario and the controllers travel. Tasks may finish in any order; their
per-block moments are merged in block order, so the statistics are bitwise the same however they ran.
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import io
import json
import math
import os
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ctrlkit import _engine, _io
from ctrlkit import _validation as v
from ctrlkit._plant import Plant, plant_for
from ctrlkit._stats import Accumulator, MethodStatistics, block_accumulators
from ctrlkit.controllers import Controller
from ctrlkit.optimal import RTOC_SOLVERS
from ctrlkit.scenario import Scenario
from ctrlkit.simulate import warn_diverged

__all__ = ["ComparisonResult", "WorkerError", "compare", "compare_rtoc_solvers", "sweep"]

#: Per-trial final states are kept for the scatter of Figure 2 up to this many trials; beyond it only the
#: statistics (and covariance ellipses) are.
KEEP_SAMPLES_UP_TO = 200_000
#: Runs with at least this many trials use every core by default.
PARALLEL_FROM = 50_000

#: Row labels of the paper's Table 3, in its order (the double integrator's; any plant's first three
#: metrics are labelled the same way, see :func:`_table_rows`).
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
        Per method: mean and standard deviation (ddof = 1) of each of the plant's figures of merit (the
        double integrator: final state error, final rate error and cost), over the trials that did not
        diverge. An attribute, as on :class:`ctrlkit.SimulationResult`.
    samples : dict of str to ndarray (trials, len(metrics)), or None
        Per-trial figures of merit, kept for up to 200,000 trials.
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

    @property
    def metrics(self) -> tuple[str, ...]:
        """The figures of merit, in the plant's order."""
        for st in self.statistics.values():
            return st.metrics
        return tuple(plant_for(self.scenario).metrics)

    def __repr__(self) -> str:
        trials = max((st.trials + st.diverged for st in self.statistics.values()), default=0)
        names = ", ".join(self.methods)
        if len(names) > 60:
            names = names[:57] + "..."
        return f"<ComparisonResult: {len(self.methods)} methods ({names}), {trials} trials>"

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
        metrics = self.metrics
        writer.writerow(
            ["method", *(f"{m}_{s}" for m in metrics for s in ("mean", "std")), "trials", "diverged"]
        )
        for name, st in self.statistics.items():
            values = [repr(float(getattr(st[m], s))) for m in metrics for s in ("mean", "std")]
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
        rows = _table_rows(self.metrics)
        first = max(24, *(len(label) + 1 for _, _, label in rows))  # 24 for Table 3, as ever
        head = "figure of merit".ljust(first) + "".join(n.rjust(width) for n in self.methods)
        lines = [head, "-" * len(head)]
        for metric, stat, label in rows:
            cells = [f"{getattr(self.statistics[n][metric], stat):.{digits}g}" for n in self.methods]
            lines.append(label.ljust(first) + "".join(c.rjust(width) for c in cells))

        def row(label, cells):
            lines.append(label.ljust(first) + "".join(str(c).rjust(width) for c in cells))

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
        """The paper's Figure 2: final state against final rate, with 1, 2 and 3 sigma ellipses.

        For the rigid body, its analogue: per method and body axis, the final attitude error component
        against the final rate component (:func:`ctrlkit.plotting.plot_final_states_rigid_body`)."""
        from ctrlkit.plotting import plot_final_states

        return plot_final_states(self, fig=fig)


def _table_rows(metrics: Sequence[str]) -> tuple[tuple[str, str, str], ...]:
    """Table 3's rows for the first three metrics: ``(metric, "mean" | "std", label)``."""
    if tuple(metrics[:3]) == tuple(m for m, s, _ in TABLE_ROWS[::2]):
        return TABLE_ROWS
    names = {"cost": "cost J"}
    return tuple(
        (m, s, f"{s} {names.get(m, m.replace('_', ' '))}" + (f" [{_UNITS[m]}]" if m in _UNITS else ""))
        for m in metrics[:3]
        for s in ("mean", "std")
    )


#: Units shown in the table rows of other plants' figures of merit (Table 3's rows stay the paper's).
_UNITS = {"final_attitude_error": "rad", "final_rate_error": "rad/s"}


class WorkerError(RuntimeError):
    """A task of a Monte Carlo run failed in a worker; the message names the method and the trials."""


def compare(
    methods: Sequence[str | Controller] | Mapping[str, str | Controller] | str | None = None,
    scenario: Any = None,
    *,
    workers: int | None = None,
    chunk_blocks: int = 16,
    progress: bool | None = None,
    keep_samples: bool | None = None,
    executor: Executor | None = None,
) -> ComparisonResult:
    """Run several methods on the same Monte Carlo draws and gather their figures of merit.

    Parameters
    ----------
    methods : sequence or mapping, optional
        Method names of the scenario's plant (for the double integrator, :data:`ctrlkit.ALL_METHODS`),
        ``"all"``, controller instances, or a mapping from labels to either. Default: the paper's six.
    scenario : Scenario or RigidBodyScenario, optional
        The setting; the paper's :class:`Scenario` by default. Its type chooses the plant.
    workers : int, optional
        Worker processes of the local pool. Default: every core for runs of 50,000 trials or more, one
        below. The result does not depend on it.
    chunk_blocks : int, default 16
        Random-number blocks (of 1024 trials) per task; memory and speed only.
    progress : bool, optional
        Show a progress bar on stderr. Default: when stderr is a terminal; it appears only for runs
        longer than about a second.
    keep_samples : bool, optional
        Keep per-trial results for Figure 2's scatter. Default: up to 200,000 trials.
    executor : concurrent.futures.Executor, optional
        Run the tasks there instead (e.g. ``distributed.Client.get_executor()``, see
        :func:`ctrlkit.dask_executor`); it is used, never shut down. The result does not depend on it.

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
    job = _job(methods, scenario, chunk_blocks, keep_samples)
    start = time.perf_counter()
    (outputs,) = _execute([job], executor, workers, progress, f"{len(job.controllers)} methods")
    return _finish(job, outputs, time.perf_counter() - start)


def compare_rtoc_solvers(scenario: Any = None, **kwargs: Any) -> ComparisonResult:
    """The paper's Table 2: RTOC's figures of merit under each solver, on the same Monte Carlo draws.

    Columns are labelled ``rtoc[pinv]``, ``rtoc[solve]``, ``rtoc[lstsq]`` and ``rtoc[analytic]``. Keyword
    arguments go to :func:`compare`.
    """
    scenario = Scenario() if scenario is None else scenario
    plant = plant_for(scenario)
    methods = {
        f"rtoc[{s}]": plant.make_controller("rtoc", dataclasses.replace(scenario, rtoc_solver=s))
        for s in RTOC_SOLVERS
    }
    return compare(methods, scenario, **kwargs)


def sweep(
    parameter: str,
    values: Sequence[Any],
    methods: Sequence[str | Controller] | Mapping[str, str | Controller] | str | None = None,
    scenario: Any = None,
    *,
    workers: int | None = None,
    chunk_blocks: int = 16,
    progress: bool | None = None,
    keep_samples: bool | None = None,
    executor: Executor | None = None,
) -> dict[Any, ComparisonResult]:
    """:func:`compare` at each value of one scenario field, e.g. ``sweep("noise_std", [0, 0.01])``.

    Every run keeps the scenario's seed, so the same vehicles are flown at every value. All the runs' tasks
    are submitted at once (a cluster stays busy across the whole sweep) and the progress bar counts trials
    over the whole sweep; each value's result is bitwise the one :func:`compare` gives. The keyword
    arguments are :func:`compare`'s; each result's ``elapsed`` is the sweep's wall time.

    Examples
    --------
    >>> runs = sweep("noise_std", [0.0, 0.02], ["pv"], Scenario(trials=50))
    >>> sorted(runs)
    [0.0, 0.02]
    """
    scenario = Scenario() if scenario is None else scenario
    fields = {f.name for f in dataclasses.fields(scenario)} if dataclasses.is_dataclass(scenario) else set()
    if parameter not in fields:
        raise ValueError(
            f"parameter must be a {type(scenario).__name__} field ({', '.join(sorted(fields))}), "
            f"got {parameter!r}"
        )
    values = list(values)
    jobs = [
        _job(methods, dataclasses.replace(scenario, **{parameter: value}), chunk_blocks, keep_samples)
        for value in values
    ]
    start = time.perf_counter()
    desc = f"{parameter} sweep ({len(values)} values)"
    outputs = _execute(jobs, executor, workers, progress, desc)
    elapsed = time.perf_counter() - start
    return {value: _finish(job, out, elapsed) for value, job, out in zip(values, jobs, outputs, strict=True)}


@dataclass(frozen=True)
class _Job:
    """One comparison to run: its scenario, plant, controllers and chunks."""

    scenario: Any
    plant: Plant
    controllers: dict[str, Any]
    chunks: list[range]
    keep: bool


def _job(methods, scenario, chunk_blocks, keep_samples) -> _Job:
    plant = plant_for(scenario)
    controllers = _controllers(plant, plant.methods if methods is None else methods, scenario)
    plant.check_step(scenario, list(controllers.values()))
    keep = scenario.trials <= KEEP_SAMPLES_UP_TO if keep_samples is None else bool(keep_samples)
    return _Job(scenario, plant, controllers, _engine.chunk_ranges(scenario.trials, chunk_blocks), keep)


def _finish(job: _Job, outputs: list, elapsed: float) -> ComparisonResult:
    """Merge a job's per-block moments in block order (the fixed order that makes results bitwise
    reproducible), and warn once per method about diverged trials."""
    scenario, metrics = job.scenario, job.plant.metrics
    statistics, samples, burden = {}, {} if job.keep else None, {}
    for label in job.controllers:
        acc = Accumulator.empty(len(metrics))
        for out in outputs:
            for block_acc in out[label][0]:
                acc = acc.merge(block_acc)
        seconds = sum(out[label][2] for out in outputs)
        burden[label] = 1e6 * seconds / (scenario.trials * scenario.steps)
        statistics[label] = MethodStatistics.from_accumulator(label, acc, metrics)
        warn_diverged(label, acc.excluded, scenario.trials, job.plant.divergence(scenario))
        if job.keep:
            samples[label] = np.concatenate([out[label][1] for out in outputs])
    return ComparisonResult(scenario, statistics, samples, elapsed, burden)


def _controllers(plant: Plant, methods, scenario) -> dict[str, Any]:
    if isinstance(methods, str):
        methods = plant.all_methods if methods == "all" else [methods]
    if isinstance(methods, Mapping):
        items = list(methods.items())
    else:
        items = [(m if isinstance(m, str) else m.name, m) for m in methods]
    if not items:
        raise ValueError("methods is empty; give at least one method, e.g. 'pv'")
    labels = [label for label, _ in items]
    if len(set(labels)) != len(labels):
        raise ValueError(f"methods has repeated labels: {labels}; use a mapping to label them apart")
    return {label: plant.make_controller(m, scenario) for label, m in items}


def _workers(workers: int | None, trials: int, ntasks: int) -> int:
    if workers is None:
        workers = (os.cpu_count() or 1) if trials >= PARALLEL_FROM else 1
    return min(v.integer("workers", workers, 1), ntasks)


def _run_chunk(plant: Plant, scenario, controllers: dict[str, Any], blocks: range, keep: bool, remote: bool):
    """Integrate every controller on one chunk's draws; per-block accumulators (and samples) per label.

    ``remote``: running in a worker, where a failure is re-raised as a :class:`WorkerError` naming the
    method and the trials (the caller sees it, not the worker's traceback)."""
    scratch = getattr(_SCRATCH, "draws", None)
    if scratch is None:
        scratch = _SCRATCH.draws = {}
    draws = plant.draw_blocks(scenario, blocks, reuse=scratch.get(plant.name))
    scratch[plant.name] = draws
    sizes = _engine.block_sizes(scenario.trials)
    plant.prepare()
    out = {}
    for label, ctrl in controllers.items():
        start = time.perf_counter()
        try:
            run = plant.integrate(ctrl, scenario, draws)
        except Exception as exc:
            if not remote:
                raise
            first, last = blocks.start * _engine.RNG_BLOCK, sum(sizes[: blocks.stop]) - 1
            raise WorkerError(
                f"method {label!r} failed on trials {first}..{last} (blocks {blocks.start}.."
                f"{blocks.stop - 1}) in a worker: {type(exc).__name__}: {exc}"
            ) from None
        seconds = time.perf_counter() - start
        accs = block_accumulators(run.samples, run.diverged, [sizes[b] for b in blocks])
        out[label] = (accs, run.samples if keep else None, seconds)
    return out


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the parent, which cancels the run."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


# The last chunk's draws, per plant, per thread of each process: the next chunk of the same size draws into
# them (warm memory); thread-local, so that comparisons run from several threads never share a buffer.
_SCRATCH = threading.local()


def _execute(jobs: list[_Job], executor, workers, progress, desc) -> list[list]:
    """Run every (job, chunk) task and return each job's outputs in chunk order.

    Inline for one local worker; otherwise every task is submitted at once to ``executor`` or to a local
    process pool, and collected as it completes. On Ctrl-C or a failure the submitted tasks are cancelled
    and the local pool's workers are ended at once.
    """
    from tqdm import tqdm

    if executor is not None and workers is not None:
        raise ValueError("give workers (the local pool) or executor, not both")
    tasks = [(j, i, blocks) for j, job in enumerate(jobs) for i, blocks in enumerate(job.chunks)]
    total = sum(job.scenario.trials for job in jobs)
    if executor is None:
        workers = _workers(workers, total, len(tasks))
    results: list[list] = [[None] * len(job.chunks) for job in jobs]
    sizes = [_engine.block_sizes(job.scenario.trials) for job in jobs]
    show = sys.stderr.isatty() if progress is None else bool(progress)
    bar = tqdm(
        total=total,
        unit="trial",
        desc=desc,
        disable=not show,
        delay=1.0,  # only runs longer than about a second show a bar
        file=sys.stderr,
        leave=False,
    )
    try:
        if executor is None and workers == 1:
            for j, i, blocks in tasks:
                job = jobs[j]
                results[j][i] = _run_chunk(job.plant, job.scenario, job.controllers, blocks, job.keep, False)
                bar.update(sum(sizes[j][b] for b in blocks))
        else:
            own = executor is None
            pool = (
                ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupts) if own else executor
            )
            futures: dict[concurrent.futures.Future, tuple[int, int, range]] = {}
            try:
                for j, i, blocks in tasks:
                    job = jobs[j]
                    args = (job.plant, job.scenario, job.controllers, blocks, job.keep, True)
                    futures[pool.submit(_run_chunk, *args)] = (j, i, blocks)
                for fut in concurrent.futures.as_completed(futures):
                    j, i, blocks = futures[fut]
                    exc = fut.exception()
                    if exc is not None:
                        if isinstance(exc, WorkerError):
                            raise WorkerError(str(exc))
                        raise WorkerError(
                            f"a worker failed on chunk {i} (blocks {blocks.start}..{blocks.stop - 1}) of "
                            f"methods {', '.join(jobs[j].controllers)}: {type(exc).__name__}: {exc}"
                        ) from exc
                    results[j][i] = fut.result()
                    bar.update(sum(sizes[j][b] for b in blocks))
            except BaseException:
                for fut in futures:
                    fut.cancel()
                if own:
                    _stop(pool)
                raise
            if own:
                pool.shutdown()
    finally:
        bar.close()
    return results


def _stop(pool: ProcessPoolExecutor) -> None:
    """End a local pool now: cancel what is queued and terminate the workers (a running chunk would
    otherwise finish first, seconds on a large run)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=0.5)
