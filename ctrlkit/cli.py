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


# ------------------------------------------------------------------------------------------------ main


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``ctrlkit`` command."""
    parser = _Parser(prog="ctrlkit", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks of unexpected errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_design(sub)
    return parser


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
        print(f"error: {exc}", file=sys.stderr)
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
