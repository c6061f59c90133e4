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
    out = np.empty((3, *np.broadcast_shapes(np.shape(a0), np.shape(b0))))
    tmp = np.empty(out.shape[1:])  # one scratch row for the three subtrahends (no temporaries)
    np.multiply(a1, b2, out=out[0])
    out[0] -= np.multiply(a2, b1, out=tmp)
    np.multiply(a2, b0, out=out[1])
    out[1] -= np.multiply(a0, b2, out=tmp)
    np.multiply(a0, b1, out=out[2])
    out[2] -= np.multiply(a1, b0, out=tmp)
    return out


def dot(a, b):
    """``a . b`` summed as ``(a0 b0 + a1 b1) + a2 b2`` for (3, ...) arrays, without temporaries."""
    out = a[0] * b[0]
    tmp = np.multiply(a[1], b[1])
    out += tmp
    out += np.multiply(a[2], b[2], out=tmp)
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
    s2 = dot(sigma, sigma)
    d = 1.0 / (1.0 + s2)
    return (1.0 - s2) * d, (2.0 * d) * sigma


def quat_to_mrp(q0, q) -> Array:
    """The short-set MRP of ``(q0, q)``: ``sign(q0) q / (1 + |q0|)`` (finite at every attitude)."""
    scale = np.copysign(1.0, q0)
    scale /= 1.0 + np.abs(q0)
    return scale * q


def quat_compose(a0, a, b0, b) -> tuple[Array, Array]:
    """``q`` with ``C(q) = C(a) C(b)``."""
    q0 = a0 * b0 - dot(a, b)
    return q0, a0 * b + b0 * a - cross(a, b)


def quat_relative(b0, b, r0, r) -> tuple[Array, Array]:
    """``q`` with ``C(q) = C(b) C(r)^T`` (``b`` relative to ``r``)."""
    q0 = b0 * r0 + dot(b, r)
    q = r0 * b - b0 * r  # the full broadcast shape, whichever of b and r is the (3, 1) constant
    q += cross(b, r)
    return q0, q


def quat_rotate(q0, q, x) -> Array:
    """``C(q) @ x`` (q a unit quaternion; x (3, m) or a (3, 1) constant)."""
    qq = dot(q, q)
    qx = dot(q, x)
    out = (q0 * q0 - qq) * x
    out += (2.0 * qx) * q
    out -= (2.0 * q0) * cross(q, x)
    return out


def quat_to_rotvec(q0, q) -> Array:
    """The rotation vector ``Phi e``, ``Phi`` in ``[0, pi]``, of a unit quaternion."""
    sign = np.copysign(1.0, q0)
    n = np.sqrt(dot(q, q))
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
    x = phi / (2.0 * np.pi)
    if x.all():  # np.sinc(x) without its zero guard: sin(pi x) / (pi x)
        y = np.pi * x
        s = np.sin(y)
        s /= y
    else:
        s = np.sinc(x)
    s *= 0.5
    return np.cos(0.5 * phi), s * v
