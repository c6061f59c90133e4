"""Pontryagin's principle in SymPy for the user's own problem: derive the conditions, check a claimed answer.

State an optimal-control problem (minimize ``phi(x(tf)) + integral(F(x, u, t), t0..tf)`` subject to
``x' = f(x, u, t)``, ``x(t0) = x0`` and, for some or all components, ``x(tf) = xf``) with SymPy expressions;
:func:`pontryagin` returns the necessary conditions, each as a named :class:`Relation`:

- the Hamiltonian ``H = F + lambda^T f``;
- stationarity ``dH/du = 0`` and, when SymPy can solve it, the control law ``u*(x, lambda, t)``;
- the adjoint equations ``lambda' = -dH/dx``;
- the boundary conditions: ``x(t0) = x0``; for each fixed final component ``x_i(tf) = xf_i`` (its
  ``lambda_i(tf)`` is then free); for each free one the transversality condition ``lambda_i(tf) = dphi/dx_i``.

:meth:`PontryaginProblem.check` verifies a claimed solution against every condition (symbolically, or
numerically at dense sample points when simplification is inconclusive, and says which);
:meth:`PontryaginProblem.boundary_value_problem` turns the two-point boundary-value problem into numpy
callables for :func:`scipy.integrate.solve_bvp`; :meth:`PontryaginProblem.closed_form` solves it with
``dsolve`` when the canonical equations are linear enough for SymPy. The final time is fixed; control
bounds are not handled.

This is the only ctrlkit module that imports sympy; ``import ctrlkit`` does not import it.

Examples
--------
The paper's problem (sec. 2.2): move ``I*theta'' = tau`` between fixed states in time ``T``, minimizing
``1/2 integral(tau**2)``:

>>> import sympy as sp
>>> from ctrlkit.symbolic import pontryagin
>>> theta, omega, tau = sp.symbols("theta omega tau", real=True)
>>> I, T = sp.symbols("I T", positive=True)
>>> thetaf, omegaf = sp.symbols("theta_f omega_f", real=True)
>>> p = pontryagin([omega, tau / I], tau**2 / 2, [theta, omega], tau,
...                initial_time=0, final_time=T, fixed_final_state=[thetaf, omegaf])
>>> p.hamiltonian
lambda_theta*omega + tau**2/2 + lambda_omega*tau/I
>>> p.control_law
{tau: -lambda_omega/I}
>>> print(p.adjoint[1])
adjoint lambda_omega: Derivative(lambda_omega(t), t) = -lambda_theta(t)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

__all__ = [
    "BoundaryValueExpressions",
    "BoundaryValueProblem",
    "CheckReport",
    "ConditionCheck",
    "Extremal",
    "PontryaginProblem",
    "Relation",
    "pontryagin",
]

_KINDS = ("definition", "state equation", "stationarity", "adjoint", "initial", "final", "transversality")


# ----------------------------------------------------------------------------------------------------------
# Named relations and check reports
@dataclass(frozen=True, eq=False, repr=False)
class Relation:
    """One named relation ``lhs = rhs`` of the necessary conditions, printable as text and as LaTeX.

    Attributes
    ----------
    name : str
        What it is, e.g. ``"adjoint lambda_omega"`` or ``"transversality lambda_theta(tf)"``.
    kind : str
        One of ``"definition"``, ``"state equation"``, ``"stationarity"``, ``"adjoint"``, ``"initial"``,
        ``"final"``, ``"transversality"``.
    lhs, rhs : sympy.Expr
        The two sides, written with the states, costates and controls as functions of time.
    at : str
        Where it must hold: ``"t"`` (all of ``[t0, tf]``), ``"t0"`` or ``"tf"``.
    """

    name: str
    kind: str
    lhs: sp.Expr
    rhs: sp.Expr
    at: str = "t"
    # in the plain symbols (x, u, lambda): on [t0, tf], residual = d/dt(claim of _variable) - _expr, or
    # _expr alone when _variable is None; at t0 or tf, _expr = _variable - (its boundary value)
    _expr: sp.Expr = field(default=sp.S.Zero, repr=False)
    _variable: sp.Symbol | None = field(default=None, repr=False)

    @property
    def equation(self) -> sp.Eq:
        """The relation as an unevaluated ``sympy.Eq``."""
        return sp.Eq(self.lhs, self.rhs, evaluate=False)

    def __str__(self) -> str:
        return f"{self.name}: {sp.sstr(self.lhs)} = {sp.sstr(self.rhs)}"

    def __repr__(self) -> str:
        return f"<Relation {self}>"

    def _repr_latex_(self) -> str:
        return rf"$\text{{{_latex_text(self.name)}:}}\quad {sp.latex(self.equation)}$"


def _latex_text(s: str) -> str:
    return s.replace("_", r"\_")


@dataclass(frozen=True, eq=False)
class ConditionCheck:
    """The verdict on one condition for a claimed solution.

    Attributes
    ----------
    condition : Relation
        The condition checked.
    holds : bool
        Whether the claimed solution satisfies it.
    residual : sympy.Expr
        ``lhs - rhs`` on the claimed solution, simplified (zero when it holds symbolically).
    method : str
        ``"symbolic"`` (the residual simplified to a definite value) or ``"numeric"`` (simplification was
        inconclusive; the residual was evaluated at sample points against ``tolerance``).
    max_residual : float or None
        The numeric path's largest ``|lhs - rhs| / max(1, |lhs|, |rhs|)`` over the samples.
    tolerance : float or None
        The numeric path's tolerance on that relative residual.
    """

    condition: Relation
    holds: bool
    residual: sp.Expr
    method: str
    max_residual: float | None = None
    tolerance: float | None = None

    @property
    def name(self) -> str:
        """The condition's name."""
        return self.condition.name

    def __str__(self) -> str:
        verdict = "holds" if self.holds else "FAILS"
        if self.method == "numeric":
            how = (
                f"numerically, at sampled values: max relative residual {self.max_residual:.3g}, tolerance "
                f"{self.tolerance:.3g}" + ("; simplify did not reach an exact 0" if self.holds else "")
            )
        else:
            how = "simplifies to 0" if self.holds else "symbolic"
        text = f"{self.name:<36} {verdict}  [{how}]"
        if not self.holds:
            text += f"\n    residual (lhs - rhs) = {sp.sstr(self.residual)}"
        return text


@dataclass(frozen=True, eq=False)
class CheckReport:
    """What :meth:`PontryaginProblem.check` found: one :class:`ConditionCheck` per condition, in order."""

    checks: tuple[ConditionCheck, ...]

    @property
    def holds(self) -> bool:
        """True when every condition holds."""
        return all(c.holds for c in self.checks)

    @property
    def failed(self) -> tuple[ConditionCheck, ...]:
        """The conditions that do not hold."""
        return tuple(c for c in self.checks if not c.holds)

    @property
    def names(self) -> tuple[str, ...]:
        """The conditions' names, in order."""
        return tuple(c.name for c in self.checks)

    def __getitem__(self, name: str) -> ConditionCheck:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no condition named {name!r}; the conditions are {list(self.names)}")

    def __str__(self) -> str:
        n_fail = len(self.failed)
        head = "all conditions hold" if n_fail == 0 else f"{n_fail} of {len(self.checks)} conditions FAIL"
        return "\n".join([head, *(str(c) for c in self.checks)])

    def _repr_markdown_(self) -> str:
        rows = ["| condition | verdict | residual (lhs − rhs) | how |", "| --- | --- | --- | --- |"]
        for c in self.checks:
            how = (
                "symbolic"
                if c.method == "symbolic"
                else f"numeric, max {c.max_residual:.2g} (tol {c.tolerance:.0e})"
            )
            res = "0" if c.holds and c.method == "symbolic" else f"${sp.latex(c.residual)}$"
            rows.append(f"| {c.name} | {'✓ holds' if c.holds else '✗ FAILS'} | {res} | {how} |")
        return "\n".join(rows)


@dataclass(frozen=True, eq=False)
class Extremal:
    """A solution of the necessary conditions in time, from :meth:`PontryaginProblem.closed_form`.

    Attributes
    ----------
    state, costate, control : dict
        Each maps a problem symbol (``theta``, ``lambda_theta``, ``tau``) to its expression in time.
    """

    state: dict
    costate: dict
    control: dict

    def claims(self) -> dict[str, dict]:
        """The keyword arguments of :meth:`PontryaginProblem.check`: ``x``, ``u`` and ``costate``."""
        return {"x": self.state, "u": self.control, "costate": self.costate}


# ----------------------------------------------------------------------------------------------------------
# The boundary-value problem as numpy callables
def _vectorized(exprs: Sequence[sp.Expr], args: Sequence[sp.Symbol]) -> Callable[..., np.ndarray]:
    """f(*arrays) -> array of shape (len(exprs), *broadcast shape): constant entries broadcast too."""
    f = sp.lambdify(list(args), list(exprs), modules="numpy", cse=True)

    def evaluate(*values: Any) -> np.ndarray:
        out = f(*values)
        shape = np.broadcast_shapes(*(np.shape(v) for v in values))
        return np.stack([np.broadcast_to(np.asarray(o, dtype=float), shape) for o in out])

    return evaluate


@dataclass(frozen=True, eq=False)
class BoundaryValueExpressions:
    """The TPBVP in SymPy (from :meth:`PontryaginProblem.boundary_value_expressions`).

    Attributes
    ----------
    y : tuple of sympy.Symbol
        The unknowns ``(x, lambda)``.
    rhs, jacobian : sympy.Matrix
        ``y' = rhs(t, y)`` (control law substituted) and ``d rhs / dy``.
    ya, yb : tuple of sympy.Symbol
        ``y(t0)`` and ``y(tf)``, the boundary residuals' arguments.
    bc, bc_jacobian_a, bc_jacobian_b : sympy.Matrix
        The ``2n`` boundary residuals (initial, then final or transversality) and their Jacobians in ``ya``
        and ``yb``.
    control : dict
        The control law ``{u_j: u_j*(x, lambda, t)}``.
    t0, tf : sympy.Expr
        The horizon.
    """

    y: tuple
    rhs: sp.Matrix
    jacobian: sp.Matrix
    ya: tuple
    yb: tuple
    bc: sp.Matrix
    bc_jacobian_a: sp.Matrix
    bc_jacobian_b: sp.Matrix
    control: dict
    t0: sp.Expr
    tf: sp.Expr


@dataclass(frozen=True, eq=False)
class BoundaryValueProblem:
    """The two-point boundary-value problem of the necessary conditions, for ``scipy.integrate.solve_bvp``.

    The unknown is ``y = (x, lambda)`` (``2n`` rows, named in ``variables``), the control is eliminated by the
    control law. ``fun(t, y)`` and ``fun_jac(t, y)`` are vectorized over the mesh (``y`` of shape
    ``(2n, m)``);
    ``bc(ya, yb)`` and ``bc_jac(ya, yb)`` are the ``2n`` boundary residuals and their Jacobians.

    Attributes
    ----------
    fun, bc, fun_jac, bc_jac : callable
        The four callables ``solve_bvp`` takes.
    control : callable
        ``control(t, y)``: the optimal control ``u*(x, lambda, t)``, shape ``(m, mesh)``.
    t0, tf : float
        The horizon.
    variables : tuple of str
        The names of the rows of ``y``.
    """

    fun: Callable[[np.ndarray, np.ndarray], np.ndarray]
    bc: Callable[[np.ndarray, np.ndarray], np.ndarray]
    fun_jac: Callable[[np.ndarray, np.ndarray], np.ndarray]
    bc_jac: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    control: Callable[[np.ndarray, np.ndarray], np.ndarray]
    t0: float
    tf: float
    variables: tuple[str, ...]
    initial_guess: np.ndarray = field(repr=False)

    def solve(
        self, nodes: int = 101, guess: np.ndarray | None = None, tol: float = 1e-8, max_nodes: int = 100_000
    ):
        """Solve with :func:`scipy.integrate.solve_bvp`; raise ``RuntimeError`` if it does not converge.

        Parameters
        ----------
        nodes : int
            Initial mesh size, uniform over ``[t0, tf]``.
        guess : array of shape (2n, nodes) or None
            Initial guess; None: each state a straight line from its initial to its fixed final value (or
            constant where the end is free), each costate zero.
        tol, max_nodes
            Passed to ``solve_bvp``.

        Returns
        -------
        scipy.optimize.OptimizeResult
            ``solve_bvp``'s result (``.sol(t)`` interpolates ``y``).
        """
        from scipy.integrate import solve_bvp

        t = np.linspace(self.t0, self.tf, int(nodes))
        if guess is None:
            guess = self.initial_guess[:, :1] + np.outer(
                self.initial_guess[:, 1] - self.initial_guess[:, 0], (t - self.t0) / (self.tf - self.t0)
            )
        guess = np.asarray(guess, dtype=float)
        if guess.shape != (len(self.variables), t.size):
            raise ValueError(f"guess must have shape {(len(self.variables), t.size)}, got {guess.shape}")
        res = solve_bvp(
            self.fun,
            self.bc,
            t,
            guess,
            fun_jac=self.fun_jac,
            bc_jac=self.bc_jac,
            tol=tol,
            max_nodes=max_nodes,
        )
        if not res.success:
            raise RuntimeError(f"solve_bvp did not converge: {res.message}")
        return res


# ----------------------------------------------------------------------------------------------------------
# The problem
def _symbols(name: str, value: Any) -> tuple[sp.Symbol, ...]:
    items = [value] if isinstance(value, sp.Basic) and not isinstance(value, sp.MatrixBase) else list(value)
    out = []
    for s in items:
        if not isinstance(s, sp.Symbol):
            raise TypeError(
                f"{name} must be a sympy Symbol or a sequence of them, got {s!r} ({type(s).__name__})"
            )
        out.append(s)
    if not out:
        raise ValueError(f"{name} must hold at least one symbol, got {value!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"{name} has repeated symbols: {out}")
    return tuple(out)


def _scalar(name: str, value: Any) -> sp.Expr:
    if isinstance(value, sp.MatrixBase) or (isinstance(value, Iterable) and not isinstance(value, str)):
        items = list(value)
        if len(items) != 1:
            shape = value.shape if isinstance(value, sp.MatrixBase) else (len(items),)
            raise ValueError(f"{name} must be a scalar expression, got a {shape} array: {value!r}")
        value = items[0]
    try:
        expr = sp.sympify(value)
    except (sp.SympifyError, TypeError):
        raise TypeError(f"{name} must be a sympy expression, got {value!r}") from None
    if not isinstance(expr, sp.Expr):
        raise TypeError(f"{name} must be a scalar sympy expression, got {value!r}")
    return expr


class PontryaginProblem:
    """The necessary conditions of an optimal-control problem; build it with :func:`pontryagin`.

    Attributes
    ----------
    state, control, costate : tuple of sympy.Symbol
        ``x``, ``u`` and ``lambda`` (named ``lambda_<state>``), as the Hamiltonian's arguments.
    time, initial_time, final_time : sympy.Expr
        ``t``, ``t0``, ``tf``.
    dynamics : sympy.Matrix
        ``f(x, u, t)``, a column.
    running_cost, terminal_cost : sympy.Expr
        ``F(x, u, t)`` and ``phi(x(tf))`` (the state symbols standing for ``x(tf)``).
    initial_state : tuple of sympy.Expr
        ``x0``.
    fixed_final_state : tuple of (sympy.Expr or None)
        ``xf``; None where the final component is free.
    hamiltonian : sympy.Expr
        ``H = F + lambda^T f``.
    control_law : dict or None
        ``{u_j: u_j*(x, lambda, t)}`` from ``dH/du = 0``, or None when SymPy could not solve it uniquely
        (``control_law_message`` says why).
    legendre_clebsch : sympy.Matrix
        ``d2H/du2``; positive (semi)definite along a minimizing extremal.
    state_equations, stationarity, adjoint, initial_conditions, final_conditions, transversality : tuple
        The conditions, each a :class:`Relation`; ``conditions`` is all of them in that order.
    """

    def __init__(
        self,
        dynamics: Any,
        running_cost: Any,
        state: Any,
        control: Any,
        time: sp.Symbol | None = None,
        *,
        terminal_cost: Any = None,
        fixed_final_state: Any = None,
        initial_state: Any = None,
        initial_time: Any = None,
        final_time: Any = None,
    ) -> None:
        self.state = _symbols("state", state)
        self.control = _symbols("control", control)
        n = len(self.state)
        if time is None:
            time = sp.Symbol("t", real=True)
        if not isinstance(time, sp.Symbol):
            raise TypeError(f"time must be a sympy Symbol, got {time!r}")
        self.time = time
        clash = (set(self.state) & set(self.control)) | ({time} & (set(self.state) | set(self.control)))
        if clash:
            raise ValueError(
                f"state, control and time must be distinct symbols; {sorted(clash, key=str)} repeat"
            )

        if isinstance(dynamics, sp.MatrixBase):
            if 1 not in dynamics.shape:
                raise ValueError(
                    f"dynamics must be a vector of {n} expressions, got a {dynamics.shape} matrix"
                )
            items = list(dynamics)
        elif isinstance(dynamics, Iterable) and not isinstance(dynamics, str):
            items = list(dynamics)
        else:
            items = [dynamics]
        if len(items) != n:
            raise ValueError(
                f"dynamics must have one equation per state: got {len(items)} expressions for the {n} states "
                f"{list(self.state)}"
            )
        self.dynamics = sp.Matrix([_scalar(f"dynamics[{i}]", e) for i, e in enumerate(items)])
        in_dynamics = self.dynamics.free_symbols
        for u in self.control:
            if u not in in_dynamics:
                raise ValueError(
                    f"control {u} does not appear in the dynamics {list(self.dynamics)}: "
                    "it cannot steer the state; check the control argument"
                )
        self.running_cost = _scalar("running_cost", running_cost)
        self.terminal_cost = sp.S.Zero if terminal_cost is None else _scalar("terminal_cost", terminal_cost)
        if self.terminal_cost.free_symbols & (set(self.control) | {time}):
            raise ValueError(
                f"terminal_cost must depend on the final state, not on the control or on {time}: "
                f"got {self.terminal_cost}"
            )

        self.initial_time = sp.Symbol("t_0", real=True) if initial_time is None else sp.sympify(initial_time)
        self.final_time = sp.Symbol("t_f", real=True) if final_time is None else sp.sympify(final_time)
        if initial_state is None:
            initial_state = [sp.Symbol(f"{x.name}_0", real=True) for x in self.state]
        self.initial_state = tuple(sp.sympify(v) for v in initial_state)
        if len(self.initial_state) != n:
            raise ValueError(
                f"initial_state must have {n} entries, one per state, got {len(self.initial_state)}"
            )
        if fixed_final_state is None:
            fixed_final_state = [None] * n
        fixed = tuple(None if v is None else sp.sympify(v) for v in fixed_final_state)
        if len(fixed) != n:
            raise ValueError(
                f"fixed_final_state must have {n} entries (None where free), got {len(fixed)}: "
                f"{fixed_final_state!r}"
            )
        self.fixed_final_state = fixed

        self.costate = tuple(sp.Symbol(f"lambda_{x.name}", real=True) for x in self.state)
        lam = sp.Matrix(self.costate)
        self.hamiltonian = self.running_cost + (lam.T * self.dynamics)[0]
        H = self.hamiltonian
        self.legendre_clebsch = sp.hessian(H, self.control)

        # functions of time, for display
        t = time
        self._x_of_t = {x: sp.Function(x.name, real=True)(t) for x in self.state}
        self._lam_of_t = {lm: sp.Function(lm.name, real=True)(t) for lm in self.costate}
        self._u_of_t = {u: sp.Function(u.name, real=True)(t) for u in self.control}
        in_time = {**self._x_of_t, **self._lam_of_t, **self._u_of_t}

        def of_t(e: sp.Expr) -> sp.Expr:
            return sp.sympify(e).subs(in_time, simultaneous=True)

        self.hamiltonian_relation = Relation("Hamiltonian", "definition", sp.Symbol("H"), H)
        self.state_equations = tuple(
            Relation(
                f"state equation {x}",
                "state equation",
                sp.Derivative(self._x_of_t[x], t),
                of_t(f),
                _expr=f,
                _variable=x,
            )
            for x, f in zip(self.state, self.dynamics, strict=True)
        )
        dH_du = [sp.diff(H, u) for u in self.control]
        self.stationarity = tuple(
            Relation(f"stationarity dH/d{u}", "stationarity", of_t(d), sp.S.Zero, _expr=d)
            for u, d in zip(self.control, dH_du, strict=True)
        )
        self.adjoint = tuple(
            Relation(
                f"adjoint {lm}",
                "adjoint",
                sp.Derivative(self._lam_of_t[lm], t),
                of_t(-sp.diff(H, x)),
                _expr=-sp.diff(H, x),
                _variable=lm,
            )
            for x, lm in zip(self.state, self.costate, strict=True)
        )
        t0, tf = self.initial_time, self.final_time
        self.initial_conditions = tuple(
            Relation(
                f"initial {x}",
                "initial",
                sp.Function(x.name, real=True)(t0),
                x0,
                at="t0",
                _expr=x - x0,
                _variable=x,
            )
            for x, x0 in zip(self.state, self.initial_state, strict=True)
        )
        final, transversality = [], []
        at_tf = {x: sp.Function(x.name, real=True)(tf) for x in self.state}
        for x, lm, xf in zip(self.state, self.costate, fixed, strict=True):
            if xf is not None:
                final.append(
                    Relation(f"final {x}", "final", at_tf[x], xf, at="tf", _expr=x - xf, _variable=x)
                )
            else:
                dphi = sp.diff(self.terminal_cost, x)
                transversality.append(
                    Relation(
                        f"transversality {lm}(tf)",
                        "transversality",
                        sp.Function(lm.name, real=True)(tf),
                        dphi.subs(at_tf, simultaneous=True),
                        at="tf",
                        _expr=lm - dphi,
                        _variable=lm,
                    )
                )
        self.final_conditions = tuple(final)
        self.transversality = tuple(transversality)

        self.control_law: dict | None = None
        self.control_law_message = ""
        try:
            sols = sp.solve(dH_du, list(self.control), dict=True)
        except NotImplementedError as exc:
            sols = None
            self.control_law_message = f"sympy could not solve dH/du = 0 for {list(self.control)}: {exc}"
        if sols is not None:
            if len(sols) == 1 and set(sols[0]) == set(self.control):
                self.control_law = {u: sols[0][u] for u in self.control}
            elif not sols:
                self.control_law_message = f"dH/du = 0 has no solution for {list(self.control)}: {dH_du}"
            else:
                self.control_law_message = (
                    f"dH/du = 0 does not determine {list(self.control)} uniquely (solutions: {sols}); "
                    "pick one and pass it as u= to check()"
                )
        self.control_law_relations = (
            tuple(Relation(f"control law {u}", "definition", u, e) for u, e in self.control_law.items())
            if self.control_law
            else ()
        )

    @property
    def in_time(self) -> dict[sp.Symbol, sp.Expr]:
        """Each state, costate and control symbol mapped to its function of time, ``theta -> theta(t)``."""
        return {**self._x_of_t, **self._lam_of_t, **self._u_of_t}

    @property
    def conditions(self) -> tuple[Relation, ...]:
        """Every necessary condition, in the order the report lists them."""
        return (
            *self.state_equations,
            *self.stationarity,
            *self.adjoint,
            *self.initial_conditions,
            *self.final_conditions,
            *self.transversality,
        )

    def __str__(self) -> str:
        lines = [str(self.hamiltonian_relation)]
        lines += [str(r) for r in self.control_law_relations] or [f"control law: {self.control_law_message}"]
        lines += [str(r) for r in self.conditions]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"PontryaginProblem(state={list(self.state)}, control={list(self.control)}, "
            f"H={sp.sstr(self.hamiltonian)})"
        )

    def _repr_latex_(self) -> str:
        rels = [self.hamiltonian_relation, *self.control_law_relations, *self.conditions]
        rows = [rf"\text{{{_latex_text(r.name)}}} &:\ {sp.latex(r.equation)}" for r in rels]
        return r"$\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}$"

    # ------------------------------------------------------------------------------------------------------
    def _claims(self, name: str, value: Any, symbols: tuple[sp.Symbol, ...]) -> dict[sp.Symbol, sp.Expr]:
        by_name = {s.name: s for s in symbols}
        if isinstance(value, Mapping):
            out = {}
            for k, v in value.items():
                key = by_name.get(k) if isinstance(k, str) else k
                if key not in symbols:
                    raise ValueError(f"{name} has an entry for {k!r}, which is not one of {list(symbols)}")
                out[key] = sp.sympify(v)
            missing = [s for s in symbols if s not in out]
            if missing:
                raise ValueError(f"{name} lacks an expression for {missing}")
            return out
        items = (
            [value] if isinstance(value, sp.Basic) and not isinstance(value, sp.MatrixBase) else list(value)
        )
        if len(items) != len(symbols):
            raise ValueError(
                f"{name} must have {len(symbols)} entries, for {list(symbols)}, got {len(items)}"
            )
        return {s: sp.sympify(v) for s, v in zip(symbols, items, strict=True)}

    def residuals(
        self, *, x: Any, costate: Any, u: Any = None, boundary: Mapping | None = None
    ) -> dict[str, tuple[sp.Expr, sp.Expr]]:
        """Each condition's two sides on a claimed solution, unsimplified: ``{name: (lhs, rhs)}``.

        Takes the arguments of :meth:`check`; solving ``lhs = rhs`` for unknown constants in the claim is how
        a derivation fits them (see ``derivations/pontryagin_double_integrator.py``).
        """
        t = self.time
        xs = self._claims("x", x, self.state)
        lams = self._claims("costate", costate, self.costate)
        if u is None:
            if self.control_law is None:
                raise ValueError(f"u is needed: the control law is unknown ({self.control_law_message})")
            us = {k: v.subs({**xs, **lams}, simultaneous=True) for k, v in self.control_law.items()}
        else:
            us = self._claims("u", u, self.control)
        claims = {**xs, **lams, **us}
        own = set(self.state) | set(self.costate) | set(self.control)
        for k, v in claims.items():
            if v.free_symbols & own:
                raise ValueError(
                    f"the claim for {k} is {v}, which uses the problem's own symbols "
                    f"{sorted(v.free_symbols & own, key=str)}: a claim is an expression in {t} and parameters"
                )
        subs = dict(boundary or {})
        known = set().union(
            *(sp.sympify(e).free_symbols for e in claims.values()),
            *(r._expr.free_symbols for r in self.conditions),
            sp.sympify(self.initial_time).free_symbols,
            sp.sympify(self.final_time).free_symbols,
        ) - {t}
        for k in subs:
            if not isinstance(k, sp.Symbol) or k not in known:
                raise ValueError(
                    f"boundary has an entry for {k!r}, which is not a symbol of the problem or of the claim "
                    f"(those are {sorted(known, key=str)})"
                )
        out = {}
        for r in self.conditions:
            if r.at == "t":
                rhs = r._expr.subs(claims, simultaneous=True)
                lhs = sp.diff(claims[r._variable], t) if r._variable is not None else sp.S.Zero
            else:
                when = self.initial_time if r.at == "t0" else self.final_time
                at_time = {k: v.subs(t, when) for k, v in claims.items()}
                # _expr = (x or lambda) - target: split it back into its two sides
                var = r._variable
                lhs = at_time[var]
                rhs = (var - r._expr).subs(at_time, simultaneous=True)
            out[r.name] = (sp.sympify(lhs).subs(subs), sp.sympify(rhs).subs(subs))
        return out

    def check(
        self,
        *,
        x: Any,
        costate: Any,
        u: Any = None,
        boundary: Mapping | None = None,
        tolerance: float = 1e-9,
        seed: int = 0,
    ) -> CheckReport:
        """Check a claimed solution against every necessary condition.

        Each residual ``lhs - rhs`` is simplified; if it simplifies to zero the condition holds, if to an
        exact nonzero number it fails. Otherwise (an expression, or a float from a numeric claim) it is
        evaluated at 16 random draws of its symbols (a seeded generator; positive symbols in [0.5, 2], others
        in [-2, 2]) times 33 times in ``[t0, tf]``, and holds when
        ``|lhs - rhs| <= tolerance * max(1, |lhs|, |rhs|)`` at every sample; the report says which conditions
        took that path.

        Parameters
        ----------
        x : mapping or sequence
            The claimed state, expressions in ``time``: ``{theta: ..., omega: ...}`` (keys symbols or their
            names) or a sequence in the order of ``state``.
        costate : mapping or sequence
            The claimed costate, likewise (keys ``lambda_<state>``).
        u : mapping, sequence or None
            The claimed control; None: the control law evaluated on the claimed state and costate (then
            stationarity holds by construction: pass ``u`` to check a claimed control as well).
        boundary : mapping or None
            Values substituted for the problem's symbols (boundary data, horizon, parameters) before checking,
            e.g. ``{omega_f: 0}`` to check a claim only in that case.
        tolerance : float
            The numeric path's relative tolerance.
        seed : int
            The numeric path's sample seed.

        Returns
        -------
        CheckReport

        Examples
        --------
        The paper's eq. (12) as printed, ``c2 = 6(theta0 - thetaf)/T**2 + (4 omega0 - 2 omegaf)/T`` (I = 1):

        >>> import sympy as sp
        >>> from ctrlkit.symbolic import pontryagin
        >>> th, om, tau, t = sp.symbols("theta omega tau t", real=True)
        >>> T = sp.Symbol("T", positive=True)
        >>> th0, om0, thf, omf = sp.symbols("theta_0 omega_0 theta_f omega_f", real=True)
        >>> p = pontryagin([om, tau], tau**2 / 2, [th, om], tau, t, initial_time=0, final_time=T,
        ...                fixed_final_state=[thf, omf])
        >>> c1 = 12 * (th0 - thf) / T**3 + 6 * (om0 + omf) / T**2
        >>> c2 = 6 * (th0 - thf) / T**2 + (4 * om0 - 2 * omf) / T
        >>> x = [c1 * t**3 / 6 - c2 * t**2 / 2 + om0 * t + th0, c1 * t**2 / 2 - c2 * t + om0]
        >>> report = p.check(x=x, costate=[c1, -c1 * t + c2])
        >>> [(c.name, c.residual) for c in report.failed]
        [('final theta', 2*T*omega_f), ('final omega', 4*omega_f)]
        """
        tolerance = float(tolerance)
        if not (0 < tolerance < 1):
            raise ValueError(f"tolerance must be in (0, 1), got {tolerance!r}")
        sides = self.residuals(x=x, costate=costate, u=u, boundary=boundary)
        rng = np.random.default_rng(seed)
        checks = []
        for r in self.conditions:
            lhs, rhs = sides[r.name]
            residual = sp.factor(sp.simplify(lhs - rhs))
            if residual == 0:
                checks.append(ConditionCheck(r, True, sp.S.Zero, "symbolic"))
            elif residual.is_number and not residual.has(sp.Float) and residual.is_zero is False:
                # an exact nonzero number; a float one (rounding of a numeric claim) goes to the numeric path
                checks.append(ConditionCheck(r, False, residual, "symbolic"))
            else:
                worst = self._numeric_residual(r.name, lhs, rhs, rng, boundary or {})
                holds = bool(worst <= tolerance)
                checks.append(ConditionCheck(r, holds, residual, "numeric", float(worst), tolerance))
        return CheckReport(tuple(checks))

    def _numeric_residual(
        self, name: str, lhs: sp.Expr, rhs: sp.Expr, rng: np.random.Generator, boundary: Mapping
    ) -> float:
        """max |lhs - rhs| / max(1, |lhs|, |rhs|) over 16 draws of the symbols x 33 times in [t0, tf]."""
        t = self.time
        t0 = sp.sympify(self.initial_time).subs(boundary)
        tf = sp.sympify(self.final_time).subs(boundary)
        symbols = sorted(
            (lhs.free_symbols | rhs.free_symbols | t0.free_symbols | tf.free_symbols) - {t}, key=str
        )
        undecidable = (
            f"cannot decide the condition {name!r}: simplify left lhs - rhs = {sp.sstr(lhs - rhs)}, and it"
        )
        try:
            f_l, f_r = (sp.lambdify([t, *symbols], e, modules="numpy") for e in (lhs, rhs))
            f_t = sp.lambdify(symbols, [t0, tf], modules="numpy")
        except Exception as exc:  # an undefined function in a claim, for instance
            raise ValueError(f"{undecidable} cannot be evaluated numerically ({exc})") from None
        worst, finite, total = 0.0, 0, 0
        for _ in range(16):
            vals = [rng.uniform(0.5, 2.0) if s.is_positive else rng.uniform(-2.0, 2.0) for s in symbols]
            a, b = (float(np.real(v)) for v in f_t(*vals))
            if not b > a:
                a, b = min(a, b), max(a, b) + 1.0
            times = np.linspace(a, b, 33).astype(complex)  # complex: sqrt or log of a negative sample is fine
            try:
                with np.errstate(all="ignore"):
                    lv = np.broadcast_to(f_l(times, *vals), times.shape)
                    rv = np.broadcast_to(f_r(times, *vals), times.shape)
            except Exception as exc:
                raise ValueError(f"{undecidable} cannot be evaluated numerically ({exc})") from None
            rel = np.abs(lv - rv) / np.maximum(1.0, np.maximum(np.abs(lv), np.abs(rv)))
            ok = np.isfinite(rel)  # a singular sample (a pole at an end point) is skipped, not counted
            finite, total = finite + int(ok.sum()), total + rel.size
            if ok.any():
                worst = max(worst, float(rel[ok].max()))
        if finite < 0.9 * total:
            raise ValueError(f"{undecidable} is not finite at {total - finite} of {total} sample points")
        return worst

    # ------------------------------------------------------------------------------------------------------
    def _require_control_law(self) -> dict:
        if self.control_law is None:
            raise ValueError(f"this needs the control law u*(x, lambda): {self.control_law_message}")
        return self.control_law

    def canonical_equations(self) -> list[sp.Eq]:
        """``x' = f`` and ``lambda' = -dH/dx`` with the control law substituted, as ODEs in time."""
        law = self._require_control_law()
        t = self.time
        in_time = {**self._x_of_t, **self._lam_of_t}
        eqs = []
        for r in (*self.state_equations, *self.adjoint):
            rhs = r._expr.subs(law, simultaneous=True).subs(in_time, simultaneous=True)
            eqs.append(sp.Eq(sp.Derivative(in_time[r._variable], t), rhs))
        return eqs

    def _parameter_values(self, parameters: Mapping | None) -> dict:
        values = {}
        for k, v in (parameters or {}).items():
            if not isinstance(k, sp.Symbol):
                raise TypeError(f"parameters keys must be sympy Symbols, got {k!r}")
            values[k] = sp.sympify(v)
        return values

    def closed_form(self, parameters: Mapping | None = None) -> Extremal:
        """Solve the canonical equations with ``dsolve`` and fit the constants to the boundary conditions.

        Works when SymPy can solve the ODEs (linear ones with constant coefficients, typically) and the
        boundary conditions for the constants. ``parameters`` are substituted first (numbers or expressions).
        Raises ``ValueError`` when either step fails.
        """
        values = self._parameter_values(parameters)
        t = self.time
        eqs = [sp.Eq(e.lhs, e.rhs.subs(values)) for e in self.canonical_equations()]
        try:
            general = sp.dsolve(eqs)
        except (NotImplementedError, ValueError) as exc:
            raise ValueError(f"dsolve could not solve the canonical equations: {exc}") from None
        general = general if isinstance(general, list) else [general]
        by_func = {eq.lhs: eq.rhs for eq in general}
        xs = {x: by_func[f] for x, f in self._x_of_t.items()}
        lams = {lm: by_func[f] for lm, f in self._lam_of_t.items()}
        constants = sorted(
            set().union(*(e.free_symbols for e in by_func.values()))
            - {t}
            - set().union(*(e.rhs.free_symbols for e in eqs)),
            key=str,
        )
        sides = self.residuals(x=xs, costate=lams)
        bcs = [
            (sides[r.name][0] - sides[r.name][1]).subs(values)
            for r in (*self.initial_conditions, *self.final_conditions, *self.transversality)
        ]
        sol = sp.solve(bcs, constants, dict=True)
        if len(sol) != 1 or set(sol[0]) != set(constants):
            raise ValueError(f"the boundary conditions do not fix the constants {constants} uniquely: {sol}")
        fit = sol[0]
        xs = {k: sp.simplify(v.subs(fit)) for k, v in xs.items()}
        lams = {k: sp.simplify(v.subs(fit)) for k, v in lams.items()}
        law = self._require_control_law()
        us = {k: sp.simplify(v.subs({**xs, **lams}, simultaneous=True).subs(values)) for k, v in law.items()}
        return Extremal(state=xs, costate=lams, control=us)

    def boundary_value_expressions(self, parameters: Mapping | None = None) -> BoundaryValueExpressions:
        """The TPBVP for ``y = (x, lambda)`` as SymPy expressions, for code generation or inspection.

        ``parameters`` (numbers or expressions) are substituted; symbols left free stay free. This is what
        :meth:`boundary_value_problem` lambdifies; a derivation that writes its own code prints these.
        """
        values = self._parameter_values(parameters)
        law = self._require_control_law()
        n = len(self.state)
        y = (*self.state, *self.costate)
        rhs = sp.Matrix(
            [
                sp.sympify(r._expr).subs(law, simultaneous=True).subs(values)
                for r in (*self.state_equations, *self.adjoint)
            ]
        )
        ya = sp.symbols(f"ya0:{2 * n}", real=True)
        yb = sp.symbols(f"yb0:{2 * n}", real=True)
        at_a, at_b = dict(zip(y, ya, strict=True)), dict(zip(y, yb, strict=True))
        bcs = [r._expr.subs(at_a, simultaneous=True) for r in self.initial_conditions]
        bcs += [r._expr.subs(at_b, simultaneous=True) for r in (*self.final_conditions, *self.transversality)]
        bc = sp.Matrix([x.subs(values) for x in bcs])
        return BoundaryValueExpressions(
            y=y,
            rhs=rhs,
            jacobian=rhs.jacobian(y),
            ya=ya,
            yb=yb,
            bc=bc,
            bc_jacobian_a=bc.jacobian(ya),
            bc_jacobian_b=bc.jacobian(yb),
            control={u: sp.sympify(v).subs(values) for u, v in law.items()},
            t0=sp.sympify(self.initial_time).subs(values),
            tf=sp.sympify(self.final_time).subs(values),
        )

    def boundary_value_problem(self, parameters: Mapping | None = None) -> BoundaryValueProblem:
        """The TPBVP for ``y = (x, lambda)`` as numpy callables for :func:`scipy.integrate.solve_bvp`.

        Parameters
        ----------
        parameters : mapping
            A number for every symbol other than the time, states and costates: the horizon ``t0, tf`` if
            symbolic, the boundary values, the physical parameters.

        Returns
        -------
        BoundaryValueProblem

        Examples
        --------
        >>> import sympy as sp
        >>> from ctrlkit.symbolic import pontryagin
        >>> th, om, tau = sp.symbols("theta omega tau", real=True)
        >>> p = pontryagin([om, tau], tau**2 / 2, [th, om], tau, initial_time=0, final_time=1,
        ...                initial_state=[0, 0], fixed_final_state=[1, 0])
        >>> res = p.boundary_value_problem().solve()
        >>> round(float(res.sol(0.25)[0]), 12)  # theta*(t) = 3 t**2 - 2 t**3 (paper, eq. 13)
        0.15625
        """
        values = self._parameter_values(parameters)
        e = self.boundary_value_expressions(values)
        t, y, ya, yb = self.time, e.y, e.ya, e.yb
        n = len(self.state)
        allowed = {t, *y, *ya, *yb}
        exprs = [*e.rhs, *e.bc, *e.control.values(), e.t0, e.tf]
        unknown = set().union(*(sp.sympify(x).free_symbols for x in exprs)) - allowed
        if unknown:
            raise ValueError(
                f"parameters needs a number for {sorted(unknown, key=str)} "
                f"(got values for {sorted(values, key=str)})"
            )
        t0, tf = e.t0, e.tf
        if not float(tf) > float(t0):
            raise ValueError(f"the final time must exceed the initial time, got t0={t0}, tf={tf}")
        f_rhs = _vectorized(list(e.rhs), [t, *y])
        f_jac = _vectorized(list(e.jacobian), [t, *y])
        f_bc = _vectorized(list(e.bc), [*ya, *yb])
        f_bja = _vectorized(list(e.bc_jacobian_a), [*ya, *yb])
        f_bjb = _vectorized(list(e.bc_jacobian_b), [*ya, *yb])
        f_u = _vectorized(list(e.control.values()), [t, *y])
        k = 2 * n

        def fun(tt: np.ndarray, yy: np.ndarray) -> np.ndarray:
            return f_rhs(tt, *yy)

        def fun_jac(tt: np.ndarray, yy: np.ndarray) -> np.ndarray:
            out = f_jac(tt, *yy)
            return out.reshape(k, k, *out.shape[1:])

        def bc(ya_: np.ndarray, yb_: np.ndarray) -> np.ndarray:
            return f_bc(*ya_, *yb_)

        def bc_jac(ya_: np.ndarray, yb_: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return f_bja(*ya_, *yb_).reshape(k, k), f_bjb(*ya_, *yb_).reshape(k, k)

        def control(tt: np.ndarray, yy: np.ndarray) -> np.ndarray:
            return f_u(tt, *yy)

        x0 = [float(sp.sympify(v).subs(values)) for v in self.initial_state]
        xf = [
            x0[i] if v is None else float(sp.sympify(v).subs(values))
            for i, v in enumerate(self.fixed_final_state)
        ]
        guess = np.zeros((k, 2))
        guess[:n, 0], guess[:n, 1] = x0, xf
        return BoundaryValueProblem(
            fun=fun,
            bc=bc,
            fun_jac=fun_jac,
            bc_jac=bc_jac,
            control=control,
            t0=float(t0),
            tf=float(tf),
            variables=tuple(s.name for s in y),
            initial_guess=guess,
        )


def pontryagin(
    dynamics: Any,
    running_cost: Any,
    state: Any,
    control: Any,
    time: sp.Symbol | None = None,
    *,
    terminal_cost: Any = None,
    fixed_final_state: Any = None,
    initial_state: Any = None,
    initial_time: Any = None,
    final_time: Any = None,
) -> PontryaginProblem:
    """The necessary conditions of ``min phi(x(tf)) + integral(F, t0..tf)`` s.t. ``x' = f(x, u, t)``.

    Parameters
    ----------
    dynamics : sequence or sympy.Matrix of n expressions
        ``f(x, u, t)``, one entry per state; every control must appear in it.
    running_cost : sympy expression
        ``F(x, u, t)``, a scalar.
    state : sequence of n sympy Symbols
        ``x``.
    control : sympy Symbol or sequence of them
        ``u``.
    time : sympy Symbol, optional
        ``t``; default ``Symbol("t", real=True)``.
    terminal_cost : sympy expression, optional
        ``phi``, in the state symbols (standing for ``x(tf)``); default 0.
    fixed_final_state : sequence of n (expression or None), optional
        ``xf``, None where the final component is free; default all free.
    initial_state : sequence of n expressions, optional
        ``x0``; default ``Symbol("<state>_0", real=True)`` for each state.
    initial_time, final_time : expression, optional
        ``t0``, ``tf`` (numbers or symbols, fixed); default ``Symbol("t_0", real=True)`` and
        ``Symbol("t_f", real=True)``.

    Returns
    -------
    PontryaginProblem

    Raises
    ------
    ValueError
        A control absent from the dynamics, a number of dynamics entries other than the number of states, a
        non-scalar cost, a wrong-length boundary vector.
    TypeError
        A state or control that is not a Symbol, an unknown keyword.

    Examples
    --------
    A pendulum-like nonlinear problem, ``theta'' = -sin(theta) + u``:

    >>> import sympy as sp
    >>> th, om, u = sp.symbols("theta omega u", real=True)
    >>> p = pontryagin([om, -sp.sin(th) + u], u**2 / 2, [th, om], u)
    >>> p.control_law, p.adjoint[0].rhs
    ({u: -lambda_omega}, lambda_omega(t)*cos(theta(t)))
    """
    return PontryaginProblem(
        dynamics,
        running_cost,
        state,
        control,
        time,
        terminal_cost=terminal_cost,
        fixed_final_state=fixed_final_state,
        initial_state=initial_state,
        initial_time=initial_time,
        final_time=final_time,
    )
