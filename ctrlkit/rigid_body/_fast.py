"""Component-major kernels for the engine and the controllers: ``(3, m)`` arrays, written out by components.

Every operation is elementwise over trials (no BLAS, no reductions along the trial axis), so a trial's numbers
do not depend on how many trials share the arrays.

Quaternion (Euler-parameter) convention of Schaub & Junkins: ``beta0 = cos(Phi/2)``, ``beta = sin(Phi/2) e``,
``C(beta) = (beta0^2 - beta.beta) I + 2 beta beta^T - 2 beta0 [beta x]``; the product giving
``C(q) = C(a) C(b)`` is ``q0 = a0 b0 - a.b``, ``q = a0 b + b0 a - a x b``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def cross(a, b):
    """``a x b`` for (3, ...) arrays (either may be a (3, 1) constant)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    x = a1 * b2
    out = np.empty((3, *x.shape))
    np.subtract(x, a2 * b1, out=out[0])
    np.multiply(a2, b0, out=out[1])
    out[1] -= a0 * b2
    np.multiply(a0, b1, out=out[2])
    out[2] -= a1 * b0
    return out


class Matrix:
    """A constant 3x3 matrix prepared for ``M @ x`` on (3, m) arrays (its columns as (3, 1) arrays).

    A diagonal matrix is one elementwise product, ``diag(M)[:, None] * x``: the same numbers as the
    column sum (its zero terms add exactly nothing to finite values).
    """

    __slots__ = ("columns", "diagonal", "value")

    def __init__(self, M) -> None:
        self.value = np.asarray(M, dtype=float)
        self.columns = tuple(np.ascontiguousarray(self.value[:, j, None]) for j in range(3))
        d = np.diag(self.value)
        self.diagonal = None if np.any(self.value - np.diag(d)) else np.ascontiguousarray(d[:, None])

    def __matmul__(self, x):
        if self.diagonal is not None:
            return self.diagonal * x
        c0, c1, c2 = self.columns
        out = c0 * x[0]
        out += c1 * x[1]
        out += c2 * x[2]
        return out


def matvec(M: Array, x) -> Array:
    """``M @ x`` for a constant 3x3 ``M`` and (3, m) ``x``."""
    out = M[:, 0, None] * x[0]
    out += M[:, 1, None] * x[1]
    out += M[:, 2, None] * x[2]
    return out


def batch_matvec(M: Array, x) -> Array:
    """``M_j @ x_j`` per trial for (3, 3, m) ``M`` and (3, m) ``x``."""
    out = M[:, 0] * x[0]
    out += M[:, 1] * x[1]
    out += M[:, 2] * x[2]
    return out


def mrp_to_quat(sigma) -> tuple[Array, Array]:
    """``(beta0, beta)`` of MRPs (3, m); ``beta0`` may be negative (long-set input)."""
    s2 = sigma[0] * sigma[0] + sigma[1] * sigma[1] + sigma[2] * sigma[2]
    d = 1.0 / (1.0 + s2)
    return (1.0 - s2) * d, (2.0 * d) * sigma


def quat_to_mrp(q0, q) -> Array:
    """The short-set MRP of ``(q0, q)``: ``sign(q0) q / (1 + |q0|)`` (finite at every attitude)."""
    scale = np.copysign(1.0, q0)
    scale /= 1.0 + np.abs(q0)
    return scale * q


def quat_compose(a0, a, b0, b) -> tuple[Array, Array]:
    """``q`` with ``C(q) = C(a) C(b)``."""
    q0 = a0 * b0 - (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
    return q0, a0 * b + b0 * a - cross(a, b)


def quat_relative(b0, b, r0, r) -> tuple[Array, Array]:
    """``q`` with ``C(q) = C(b) C(r)^T`` (``b`` relative to ``r``)."""
    q0 = b0 * r0 + (b[0] * r[0] + b[1] * r[1] + b[2] * r[2])
    q = r0 * b - b0 * r  # the full broadcast shape, whichever of b and r is the (3, 1) constant
    q += cross(b, r)
    return q0, q


def quat_rotate(q0, q, x) -> Array:
    """``C(q) @ x`` (q a unit quaternion; x (3, m) or a (3, 1) constant)."""
    qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2]
    qx = q[0] * x[0] + q[1] * x[1] + q[2] * x[2]
    out = (q0 * q0 - qq) * x
    out += (2.0 * qx) * q
    out -= (2.0 * q0) * cross(q, x)
    return out


def quat_to_rotvec(q0, q) -> Array:
    """The rotation vector ``Phi e``, ``Phi`` in ``[0, pi]``, of a unit quaternion."""
    sign = np.copysign(1.0, q0)
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
    a0 = np.abs(q0)
    small = n < 1e-6
    # 2 atan2(n, a0)/n, and its series 2/a0 (1 - (n/a0)^2/3) where n is tiny (a0 ~ 1 there)
    ratio = np.where(
        small, 2.0 / a0 * (1.0 - (n / a0) ** 2 / 3.0), 2.0 * np.arctan2(n, a0) / np.where(small, 1.0, n)
    )
    return (sign * ratio) * q


def rotvec_to_quat(v) -> tuple[Array, Array]:
    """The quaternion of the frame rotation ``R(v)`` (v (3, m)): ``(cos(|v|/2), sin(|v|/2) v/|v|)``."""
    phi = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return np.cos(0.5 * phi), (0.5 * np.sinc(phi / (2.0 * np.pi))) * v
