"""The ``ctrlkit`` command line.

Exit status: 0 success; 2 bad input or usage (one line on stderr, no traceback); 1 an unexpected failure
(a short message; the traceback only with ``--debug``); 130 interrupted by Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from ctrlkit import _io
from ctrlkit.specs import SecondOrderSpec, design_pv

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(Exception):
    """Bad input on the command line: reported in one line with exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors become one line and exit 2
        raise UsageError(f"{self.prog}: {message}")


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _count(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


# ---------------------------------------------------------------------------------------------- design


def _add_design(sub) -> None:
    p = sub.add_parser(
        "design",
        help="P+V gains from time-domain specifications",
        description="P+V gains from a damping ratio (or overshoot) and a settling (or rise) time.",
    )
    damping = p.add_mutually_exclusive_group()
    damping.add_argument("--damping-ratio", type=_number, help="damping ratio xi in (0, 1)")
    damping.add_argument("--overshoot", type=_number, help="percent overshoot, instead of xi")
    timing = p.add_mutually_exclusive_group()
    timing.add_argument("--settling-time", type=_number, help="settling time ts [s]")
    timing.add_argument("--rise-time", type=_number, help="rise time tr = 1.8/omega_n [s]")
    p.add_argument("--inertia", type=_number, default=1.0, help="nominal inertia I (default 1)")
    p.add_argument(
        "--settling-rule",
        type=_number,
        default=4.6,
        help="R in ts = R/(xi*omega_n); the paper's 4.6 (default), textbooks' 4.0 for 2 %%",
    )
    p.add_argument("--json", metavar="PATH|-", help="write the design as JSON ('-' for stdout only)")
    p.set_defaults(run=_run_design)


def spec_from_args(args: argparse.Namespace) -> SecondOrderSpec:
    """The :class:`SecondOrderSpec` named by ``--damping-ratio/--overshoot`` and a time option."""
    if args.settling_time is None and args.rise_time is None:
        raise UsageError("give --settling-time or --rise-time")
    if args.damping_ratio is None and args.overshoot is None:
        raise UsageError("give --damping-ratio or --overshoot")
    common = {"settling_rule": args.settling_rule, "inertia": args.inertia}
    if args.overshoot is not None:
        return SecondOrderSpec.from_overshoot(
            args.overshoot, settling_time=args.settling_time, rise_time=args.rise_time, **common
        )
    if args.rise_time is not None:
        return SecondOrderSpec.from_rise_time(args.rise_time, damping_ratio=args.damping_ratio, **common)
    return SecondOrderSpec(damping_ratio=args.damping_ratio, settling_time=args.settling_time, **common)


def _run_design(args: argparse.Namespace) -> int:
    if args.json not in (None, "-"):
        _io.check_writable("--json", args.json)
    design = design_pv(spec_from_args(args))
    measured = design.step_info()
    payload = design.to_dict()
    payload["measured"] = {
        "rise_time": measured.rise_time,
        "settling_time": measured.settling_time,
        "overshoot": measured.overshoot,
    }
    if args.json == "-":
        print(json.dumps(payload, indent=2))
        return EXIT_OK
    if args.json is not None:
        _io.write_text(args.json, json.dumps(payload, indent=2) + "\n")
    rule = design.settling_rule
    rows = [
        ("KP", f"{design.kp:.6g}", ""),
        ("KV", f"{design.kv:.6g}", ""),
        ("natural frequency [rad/s]", f"{design.natural_frequency:.6g}", ""),
        ("damping ratio", f"{design.damping_ratio:.6g}", ""),
        ("rise time [s]", f"{design.rise_time:.4f}", f"{measured.rise_time:.4f}"),
        ("settling time [s]", f"{design.settling_time:.4f}", f"{measured.settling_time:.4f}"),
        ("overshoot [%]", "", f"{measured.overshoot:.3f}"),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"P+V design for I = {design.inertia:g}")
    print(f"{'':{width}}  {'formula':>10}  {'measured':>10}")
    for name, formula, meas in rows:
        print(f"{name:{width}}  {formula:>10}  {meas:>10}")
    print(
        f"formula: tr = 1.8/wn, ts = {rule:g}/(xi*wn); measured: control.step_info, "
        f"10-90 % rise, {100 * measured.settling_band:g} % settling band"
    )
    return EXIT_OK


# ---------------------------------------------------------------------------------------- scenarios


def _add_scenario_options(p: argparse.ArgumentParser, trials: int = 1000) -> None:
    from ctrlkit.optimal import RTOC_SOLVERS
    from ctrlkit.scenario import UPDATE_MODES

    g = p.add_argument_group("scenario (defaults: the paper's)")
    g.add_argument("--trials", type=_count, default=trials, help=f"Monte Carlo trials (default {trials})")
    g.add_argument("--seed", type=_count, default=0, help="random seed (default 0)")
    g.add_argument("--step", type=_number, default=0.01, help="RK4 step h [s] (default 0.01)")
    g.add_argument("--start-time", type=_number, default=0.0, help="t0 [s] (default 0)")
    g.add_argument("--final-time", type=_number, default=1.0, help="tf [s] (default 1)")
    g.add_argument("--theta0", type=_number, default=0.0, help="initial angle (default 0)")
    g.add_argument("--omega0", type=_number, default=0.0, help="initial rate (default 0)")
    g.add_argument("--thetaf", type=_number, default=1.0, help="final angle (default 1)")
    g.add_argument("--omegaf", type=_number, default=0.0, help="final rate (default 0)")
    g.add_argument("--noise-std", type=_number, default=0.01, help="sensor noise sigma (default 0.01)")
    g.add_argument("--inertia", type=_number, default=1.0, help="nominal inertia I0 (default 1)")
    g.add_argument(
        "--inertia-spread", type=_number, default=0.1, help="I ~ U(I0(1-s), I0(1+s)) (default 0.1)"
    )
    g.add_argument("--damping-ratio", type=_number, help="design KP, KV from xi (with --settling-time)")
    g.add_argument("--settling-time", type=_number, help="design KP, KV from ts (with --damping-ratio)")
    g.add_argument("--kp", type=_number, help="P+V position gain (default: designed, 119.95 for I0 = 1)")
    g.add_argument("--kv", type=_number, help="P+V velocity gain (default: designed, 15.33 for I0 = 1)")
    g.add_argument("--kp-tuned", type=_number, default=280.0, help="KP of di_patch_tuned (default 280)")
    g.add_argument("--det-threshold", type=_number, default=1e-3, help="RTOC switch |det T| (default 1e-3)")
    g.add_argument("--update", choices=UPDATE_MODES, default="continuous", help="control evaluation")
    g.add_argument("--rtoc-solver", choices=RTOC_SOLVERS, default="pinv", help="RTOC solver (default pinv)")
    g.add_argument(
        "--replan-interval",
        type=_number,
        help="RTOC re-plan period [s], a whole multiple of --step (default: every step)",
    )


def scenario_from_args(args: argparse.Namespace):
    """The :class:`~ctrlkit.Scenario` named by the scenario options."""
    from ctrlkit.scenario import Scenario

    kp, kv = args.kp, args.kv
    designed = args.damping_ratio is not None or args.settling_time is not None
    if designed:
        if args.damping_ratio is None or args.settling_time is None:
            raise UsageError("give --damping-ratio and --settling-time together")
        if kp is not None or kv is not None:
            raise UsageError("give either --damping-ratio/--settling-time or --kp/--kv, not both")
        spec = SecondOrderSpec(
            damping_ratio=args.damping_ratio, settling_time=args.settling_time, inertia=args.inertia
        )
        design = design_pv(spec)
        kp, kv = design.kp, design.kv
    return Scenario(
        trials=args.trials,
        seed=args.seed,
        step=args.step,
        start_time=args.start_time,
        final_time=args.final_time,
        theta0=args.theta0,
        omega0=args.omega0,
        thetaf=args.thetaf,
        omegaf=args.omegaf,
        noise_std=args.noise_std,
        inertia=args.inertia,
        inertia_spread=args.inertia_spread,
        kp=kp,
        kv=kv,
        kp_tuned=args.kp_tuned,
        det_threshold=args.det_threshold,
        update=args.update,
        rtoc_solver=args.rtoc_solver,
        replan_interval=args.replan_interval,
    )


def _methods(text: str) -> list[str]:
    from ctrlkit.controllers import ALL_METHODS

    if text == "all":
        return list(ALL_METHODS)
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in ALL_METHODS]
    if unknown or not names:
        raise UsageError(
            f"--methods: unknown method {', '.join(map(repr, unknown)) or repr(text)}; valid: "
            f"{','.join(ALL_METHODS)} or all"
        )
    return names


def _output(name: str, path: str | None) -> str | None:
    if path is not None and path != "-":
        _io.check_writable(name, path)
    return path


def _save_figure(make_figure, path: str) -> None:
    """Draw ``make_figure()`` off screen and write it atomically to ``path`` (format from the suffix)."""
    import matplotlib

    matplotlib.use("Agg")  # a command line draws no windows
    fig = make_figure()
    _io.write_with(path, lambda tmp: fig.savefig(tmp, dpi=130, format=Path(path).suffix[1:] or "png"))


# ----------------------------------------------------------------------------------------- simulate


def _add_simulate(sub) -> None:
    from ctrlkit.controllers import ALL_METHODS

    p = sub.add_parser(
        "simulate",
        help="simulate one method over many trials",
        description="Simulate one method; print a one-line summary, optionally plot its time response.",
    )
    p.add_argument("--method", required=True, choices=ALL_METHODS, help="the control method")
    _add_scenario_options(p)
    p.add_argument("--plot", metavar="PATH", help="time response figure (nominal and a few trials)")
    p.set_defaults(run=_run_simulate)


def _run_simulate(args: argparse.Namespace) -> int:
    from ctrlkit.simulate import simulate

    _output("--plot", args.plot)
    scenario = scenario_from_args(args)
    if args.plot and scenario.trials > 20_000:
        raise UsageError("--plot keeps every trial's trajectory; use --trials 20000 or fewer with it")
    result = simulate(args.method, scenario, trajectories=bool(args.plot))
    st = result.statistics()
    print(
        f"{args.method}: {st.trials} trials, final state error {st.final_state_error.mean:+.4g} "
        f"± {st.final_state_error.std:.3g}, final rate error {st.final_rate_error.mean:+.4g} "
        f"± {st.final_rate_error.std:.3g}, cost {st.cost.mean:.5g} ± {st.cost.std:.3g}"
        + (f", {st.diverged} diverged" if st.diverged else "")
    )
    if args.plot:
        _save_figure(result.plot, args.plot)
    return EXIT_OK


# ------------------------------------------------------------------------------------------ compare


def _add_compare(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="Monte Carlo comparison of several methods (the paper's Table 3)",
        description="Run methods on the same Monte Carlo draws and print their figures of merit.",
    )
    p.add_argument(
        "--methods",
        default="pv,open_loop,rtoc,di_patch,di_patch_tuned,cli_patch",
        help="comma-separated method names, or all (default: the paper's six)",
    )
    _add_scenario_options(p)
    p.add_argument("--workers", type=_count, help="worker processes (default: all cores from 50,000 trials)")
    p.add_argument("--json", metavar="PATH", help="write the statistics as JSON ('-' for stdout only)")
    p.add_argument("--csv", metavar="PATH", help="write the statistics as CSV")
    p.add_argument("--plot", metavar="PATH", help="write Figure 2 (final states with sigma ellipses)")
    p.add_argument(
        "--burden",
        action="store_true",
        help="also put the measured burden (µs per trial-step) in the JSON; a timing, so not reproducible",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    p.set_defaults(run=_run_compare)


def _run_compare(args: argparse.Namespace) -> int:
    from ctrlkit.montecarlo import compare

    for name in ("json", "csv", "plot"):
        _output(f"--{name}", getattr(args, name))
    methods = _methods(args.methods)
    scenario = scenario_from_args(args)
    result = compare(methods, scenario, workers=args.workers, progress=None if not args.quiet else False)
    if args.json == "-":
        sys.stdout.write(result.to_json(burden=args.burden))
    elif args.json:
        result.to_json(args.json, burden=args.burden)
    if args.csv:
        result.to_csv(args.csv)
    if args.plot:
        _save_figure(result.plot, args.plot)
    if not args.quiet and args.json != "-":
        print(result.table())
        print(f"({scenario.trials} trials per method, seed {scenario.seed}, {result.elapsed:.2f} s)")
    return EXIT_OK


# ---------------------------------------------------------------------------------------- reproduce


def _add_reproduce(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="re-run the paper's experiment and report, cell by cell, what reproduces",
        description="Run the paper's Monte Carlo (Tables 2 and 3, Figure 2) and compare with its numbers.",
    )
    p.add_argument(
        "--trials", type=_count, default=1000, help="trials per method (default 1000, the paper's)"
    )
    p.add_argument("--seed", type=_count, default=0, help="random seed (default 0)")
    p.add_argument("--out", default="reproduction", help="output folder (default: reproduction/)")
    p.add_argument("--workers", type=_count, help="worker processes (default: all cores from 50,000 trials)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_run_reproduce)


def _run_reproduce(args: argparse.Namespace) -> int:
    from ctrlkit.montecarlo import compare, compare_rtoc_solvers
    from ctrlkit.paper import TABLE2, reproduction_report
    from ctrlkit.scenario import Scenario

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: {str(out)!r} exists and is not a folder")
    if not out.parent.is_dir():
        raise UsageError(f"--out: the folder {str(out.parent)!r} does not exist")
    scenario = Scenario(trials=args.trials, seed=args.seed)
    progress = False if args.quiet else None
    table3 = compare(scenario=scenario, workers=args.workers, progress=progress)
    # Table 2 as the paper ran it: h = 0.001 s, RTOC re-planning every 0.01 s
    table2_setting = scenario.replace(step=0.001, replan_interval=0.01)
    table2 = compare_rtoc_solvers(table2_setting, workers=args.workers, progress=progress)
    report = reproduction_report(table3)
    report2 = reproduction_report(table2, {"rtoc[pinv]": TABLE2["pinv"]}, title="Table 2 (RTOC, pinv column)")

    out.mkdir(exist_ok=True)
    table3.to_json(out / "table3.json")
    table3.to_csv(out / "table3.csv")
    table2.to_csv(out / "table2.csv")
    _save_figure(table3.plot, str(out / "figure2.png"))
    markdown = report.to_markdown() + "\n" + _table2_markdown(table2, report2)
    _io.write_text(out / "report.md", markdown)

    print("Table 3, measured:")
    print(table3.table())
    print()
    print("Paper vs measured:")
    print(report.table())
    print()
    print("Table 2 (RTOC by solver), measured:")
    print(table2.table())
    print()
    print(f"wrote {', '.join(str(out / n) for n in _REPRODUCE_FILES)}")
    return EXIT_OK


_REPRODUCE_FILES = ("table3.json", "table3.csv", "table2.csv", "figure2.png", "report.md")


def _table2_markdown(table2, report2) -> str:
    lines = [
        "# Table 2: RTOC by solver",
        "",
        "The paper's set-up for Table 2: RK4 with h = 0.001 s, RTOC re-planning every 0.01 s "
        "(`Scenario(step=0.001, replan_interval=0.01)`); the same Monte Carlo draws under each solver of "
        "[T] p = b (ctrlkit's, not MATLAB's):",
        "",
        "```",
        table2.table(),
        "```",
        "",
        "The paper's pinv column is compared below. Its '1/[T]' column has no counterpart: MATLAB's 1/[T] "
        "is not a solve of [T] p = b.",
        "",
    ]
    body = report2.to_markdown().split("\n", 1)[1]
    return "\n".join(lines) + body


# ------------------------------------------------------------------------------------------------ main


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ctrlkit`` command."""
    parser = _Parser(
        prog="ctrlkit",
        description="Control design from specifications, minimum-energy plans, and the Monte Carlo "
        "comparison of 'Autonomous Vehicle Control Comparison' (Vehicles, 2022).",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of unexpected errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_design(sub)
    _add_simulate(sub)
    _add_compare(sub)
    _add_reproduce(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    """The message on one line, whatever the input that went into it (newlines are shown escaped)."""
    return str(exc).replace("\r", "\\r").replace("\n", "\\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ctrlkit`` command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            raise UsageError("ctrlkit: give a command; see 'ctrlkit --help'")
        return args.run(args)
    except (UsageError, ValueError) as exc:
        if debug and not isinstance(exc, UsageError):
            traceback.print_exc()
        print(f"error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # an unexpected failure: short message unless --debug
        if debug:
            traceback.print_exc()
        else:
            print(f"unexpected error: {type(exc).__name__}: {exc} (rerun with --debug)", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
