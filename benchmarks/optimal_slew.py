"""The rigid body's true minimum-energy slew: its speed, python-control's direct method, the eigenaxis waste.

    python benchmarks/optimal_slew.py [--json PATH] [--plot PATH] [--quick]

1. one ``ctrlkit.optimal_slew`` solve of RIGID_BODY.md's default slew (J0 = diag(1, 1.5, 2), 1 rad about
   (1, 1, 1)/sqrt(3) in 1 s, rest to rest), warm, best of 5 (target <= 1 s);
2. ``control.optimal.solve_ocp`` on the same problem (trapezoidal collocation, SLSQP, the eigenaxis plan as
   its initial guess) at 10 and 20 intervals (10 only with --quick): its time, its cost and that cost's
   error against optimal_slew's, and the time ratio;
3. the energy the eigenaxis plan (with its transport-theorem torque) wastes against the optimum: for the
   default slew, and for a sweep of asymmetry J(a) = diag(1, 1 + a/2, 1 + a) (a = 1 is J0) at 1 and 2 rad.

``--plot PATH`` also draws the default slew's two torque histories side by side and its costates.
``run(quick)`` returns the numbers as a dict, for benchmarks/run.py.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ctrlkit.rigid_body import EigenaxisPlan, mrp_b_matrix
from ctrlkit.rigid_body.optimal_slew import optimal_slew

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling benchmark modules

from _timing import best_of

J0 = np.diag([1.0, 1.5, 2.0])
AXIS = np.ones(3) / np.sqrt(3)
SIGMA_F = np.tan(0.25) * AXIS
ASYMMETRY = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)


def solve_ocp_slew(intervals: int) -> tuple[float, float, bool]:
    """(seconds, cost, success) of control.optimal.solve_ocp on the default slew."""
    import control as ct
    import control.optimal as opt

    Jinv = np.linalg.inv(J0)

    def update(t, x, u, params):
        return np.concatenate([mrp_b_matrix(x[:3]) @ x[3:] / 4, Jinv @ (u - np.cross(x[3:], J0 @ x[3:]))])

    sys_rb = ct.nlsys(update, None, states=6, inputs=3, outputs=6, name="rigid_body")
    xf = np.concatenate([SIGMA_F, np.zeros(3)])
    plan = EigenaxisPlan(sigma0=(0, 0, 0), sigmaf=SIGMA_F, inertia=J0)
    timepts = np.linspace(0.0, 1.0, intervals + 1)
    guess = (np.vstack([plan.attitude(timepts).T, plan.rate(timepts).T]), plan.torque(timepts).T)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = opt.solve_ocp(
            sys_rb,
            timepts,
            np.zeros(6),
            lambda x, u: u @ u / 2,
            terminal_constraints=[opt.state_range_constraint(sys_rb, xf, xf)],
            initial_guess=guess,
            trajectory_method="collocation",
            print_summary=False,
        )
    return time.perf_counter() - start, float(result.cost), bool(result.success)


def excess(inertia, angle: float) -> tuple[float, float, float]:
    """(eigenaxis cost, optimal cost, excess in %) for ``angle`` rad about (1, 1, 1)/sqrt(3) in 1 s."""
    sigmaf = np.tan(angle / 4) * AXIS
    plan = EigenaxisPlan(sigma0=(0, 0, 0), sigmaf=sigmaf, inertia=inertia)
    slew = optimal_slew((0, 0, 0), sigmaf, inertia=inertia)
    return plan.cost, slew.cost, 100.0 * (plan.cost / slew.cost - 1.0)


def run(quick: bool = False) -> dict:
    optimal_slew((0, 0, 0), SIGMA_F, inertia=J0)  # warm: scipy's import, first allocations
    seconds = best_of(lambda: optimal_slew((0, 0, 0), SIGMA_F, inertia=J0))
    slew = optimal_slew((0, 0, 0), SIGMA_F, inertia=J0)
    eig_cost, opt_cost, pct = excess(J0, 1.0)
    out = {
        "optimal_slew": {
            "seconds": seconds,
            "cost": slew.cost,
            "nodes": slew.nodes,
            "residual": slew.residual,
        },
        "eigenaxis_cost": eig_cost,
        "eigenaxis_excess_percent": pct,
        "solve_ocp": [],
        "asymmetry_sweep": [],
    }
    for intervals in (10,) if quick else (10, 20):
        sec, cost, success = solve_ocp_slew(intervals)
        out["solve_ocp"].append(
            {
                "intervals": intervals,
                "seconds": sec,
                "cost": cost,
                "cost_error": cost - slew.cost,
                "success": success,
                "time_ratio": sec / seconds,
            }
        )
    for a in ASYMMETRY:
        inertia = np.diag([1.0, 1.0 + a / 2, 1.0 + a])
        row = {"a": a}
        for angle in (1.0, 2.0):
            eig_cost, opt_cost, pct = excess(inertia, angle)
            row[f"excess_percent_{angle:g}rad"] = pct
            row[f"optimal_cost_{angle:g}rad"] = opt_cost
        out["asymmetry_sweep"].append(row)
    return out


def report(out: dict) -> str:
    s = out["optimal_slew"]
    lines = [
        "Default slew (J0 = diag(1, 1.5, 2), 1 rad about (1,1,1)/sqrt(3), 1 s, rest to rest):",
        f"  optimal_slew       {s['seconds'] * 1e3:8.1f} ms   cost {s['cost']:.6f}   ({s['nodes']} nodes)",
        f"  eigenaxis plan                   cost {out['eigenaxis_cost']:.6f}   "
        f"excess {out['eigenaxis_excess_percent']:.2f} %",
    ]
    for r in out["solve_ocp"]:
        lines.append(
            f"  solve_ocp, {r['intervals']:2d} int. {r['seconds'] * 1e3:8.1f} ms   cost {r['cost']:.6f}   "
            f"error {r['cost_error']:+.4f}   {r['time_ratio']:.0f}x optimal_slew's time"
            + ("" if r["success"] else "   (did not converge)")
        )
    lines += ["", "Eigenaxis excess cost, J(a) = diag(1, 1 + a/2, 1 + a), about (1,1,1)/sqrt(3) in 1 s:"]
    lines.append("       a   1 rad    2 rad")
    for r in out["asymmetry_sweep"]:
        lines.append(f"  {r['a']:6.2f}  {r['excess_percent_1rad']:5.2f} %  {r['excess_percent_2rad']:5.2f} %")
    return "\n".join(lines)


def plot(path: Path) -> None:
    """The default slew: eigenaxis and optimal torques side by side, and the optimal slew's costates."""
    import matplotlib.pyplot as plt

    slew = optimal_slew((0, 0, 0), SIGMA_F, inertia=J0)
    plan = EigenaxisPlan(sigma0=(0, 0, 0), sigmaf=SIGMA_F, inertia=J0)
    t = np.linspace(0.0, 1.0, 201)
    lam_sigma, lam_omega = slew.costates(t)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharex=True, constrained_layout=True)
    for i, color in enumerate(("C0", "C1", "C2")):
        axes[0].plot(t, plan.torque(t)[:, i], color=color, ls="--", label=f"eigenaxis $\\tau_{i + 1}$")
        axes[0].plot(t, slew.torque(t)[:, i], color=color, label=f"optimal $\\tau_{i + 1}$")
        axes[1].plot(t, lam_sigma[:, i], color=color, label=f"$\\lambda_{{\\sigma,{i + 1}}}$")
        axes[2].plot(t, lam_omega[:, i], color=color, label=f"$\\lambda_{{\\omega,{i + 1}}}$")
    axes[0].set_title(f"torque (N m): J = {plan.cost:.3f} vs {slew.cost:.3f}")
    axes[1].set_title("costate of $\\sigma_{BF}$")
    axes[2].set_title("costate of $\\omega$ ($\\tau = -J^{-1}\\lambda_\\omega$)")
    for ax in axes:
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    parser.add_argument("--plot", type=Path, help="draw the torques and costates of the default slew here")
    parser.add_argument("--quick", action="store_true", help="solve_ocp at 10 intervals only")
    args = parser.parse_args(argv)
    out = run(quick=args.quick)
    print(report(out))
    if args.plot:
        plot(args.plot)
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
