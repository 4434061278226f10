"""Spreading and interpolation with the 4-point cosine delta kernel.

Grid node (j, i) sits at (x0 + i h, y0 + j h); fields are (2, ny, nx) with
component first and x fastest; indices wrap periodically. With
phi(r) = (1 + cos(pi r / 2)) / 4 for |r| <= 2 the operators are

    spread:  f[c, j, i] += w * sum_p F[p, c] phi(x_i - X_p) phi(y_j - Y_p)
    interp:  U[p, c]     = sum_{j, i} u[c, j, i] phi(x_i - X_p) phi(y_j - Y_p)

and with w = ds / h**2 they are exact discrete adjoints:
h**2 <spread F, u> = ds <F, interp u>.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _weights(s):
    """Base index and the four kernel weights for a coordinate in cells."""
    base = math.floor(s) - 1
    r = s - base  # distance to node `base`, in [1, 2)
    q = 0.5 * math.pi
    w0 = 0.25 * (1.0 + math.cos(q * r))
    w1 = 0.25 * (1.0 + math.cos(q * (r - 1.0)))
    w2 = 0.25 * (1.0 + math.cos(q * (r - 2.0)))
    w3 = 0.25 * (1.0 + math.cos(q * (r - 3.0)))
    return base, w0, w1, w2, w3


@njit(cache=True)
def spread(X, F, w, x0, y0, h, out):
    """Add w * F (n, 2) at points X (n, 2), m, onto out (2, ny, nx)."""
    ny, nx = out.shape[1], out.shape[2]
    inv_h = 1.0 / h
    for p in range(X.shape[0]):
        bx, a0, a1, a2, a3 = _weights((X[p, 0] - x0) * inv_h)
        by, b0, b1, b2, b3 = _weights((X[p, 1] - y0) * inv_h)
        wx = (a0, a1, a2, a3)
        wy = (b0, b1, b2, b3)
        fx = F[p, 0] * w
        fy = F[p, 1] * w
        for b in range(4):
            j = (by + b) % ny
            cy = wy[b]
            for a in range(4):
                i = (bx + a) % nx
                c = wx[a] * cy
                out[0, j, i] += fx * c
                out[1, j, i] += fy * c


@njit(cache=True)
def interpolate(X, u, x0, y0, h, out):
    """Velocity of the field u (2, ny, nx) at points X (n, 2) into out (n, 2)."""
    ny, nx = u.shape[1], u.shape[2]
    inv_h = 1.0 / h
    for p in range(X.shape[0]):
        bx, a0, a1, a2, a3 = _weights((X[p, 0] - x0) * inv_h)
        by, b0, b1, b2, b3 = _weights((X[p, 1] - y0) * inv_h)
        wx = (a0, a1, a2, a3)
        wy = (b0, b1, b2, b3)
        sx = 0.0
        sy = 0.0
        for b in range(4):
            j = (by + b) % ny
            cy = wy[b]
            for a in range(4):
                i = (bx + a) % nx
                c = wx[a] * cy
                sx += u[0, j, i] * c
                sy += u[1, j, i] * c
        out[p, 0] = sx
        out[p, 1] = sy


# ---------------------------------------------------------------------------
# NumPy references (dense, obviously correct, slow)
# ---------------------------------------------------------------------------

def phi_reference(r):
    r = np.asarray(r, dtype=float)
    return np.where(np.abs(r) <= 2.0, 0.25 * (1.0 + np.cos(0.5 * np.pi * r)), 0.0)


def _periodic_distance(xg, xp, length):
    d = xg[None, :] - xp[:, None]
    return (d + 0.5 * length) % length - 0.5 * length


def weight_matrices_reference(X, shape, x0, y0, h):
    """phi((x_i - X_p)/h) (n, nx) and phi((y_j - Y_p)/h) (n, ny), periodic."""
    ny, nx = shape
    xg = x0 + h * np.arange(nx)
    yg = y0 + h * np.arange(ny)
    wx = phi_reference(_periodic_distance(xg, X[:, 0], nx * h) / h)
    wy = phi_reference(_periodic_distance(yg, X[:, 1], ny * h) / h)
    return wx, wy


def spread_reference(X, F, w, x0, y0, h, shape):
    wx, wy = weight_matrices_reference(X, shape, x0, y0, h)
    return w * np.einsum("pc,pj,pi->cji", F, wy, wx)


def interpolate_reference(X, u, x0, y0, h):
    wx, wy = weight_matrices_reference(X, u.shape[1:], x0, y0, h)
    return np.einsum("cji,pj,pi->pc", u, wy, wx)
