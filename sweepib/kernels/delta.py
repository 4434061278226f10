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
def _axis(s, n):
    """The four periodic node indices and kernel weights along one axis for
    a coordinate s in cells.

    With r = s - base in [1, 2) the four distances are r, r-1, r-2, r-3 and
    cos(pi (r - k) / 2) cycles through c, s, -c, -s (c = cos, s = sin of
    pi r / 2): one sine and one cosine instead of four cosines; one modulo
    instead of four.
    """
    base = math.floor(s) - 1
    theta = 0.5 * math.pi * (s - base)
    c = math.cos(theta)
    sn = math.sin(theta)
    i0 = base % n
    i1 = i0 + 1 if i0 + 1 < n else i0 + 1 - n
    i2 = i1 + 1 if i1 + 1 < n else i1 + 1 - n
    i3 = i2 + 1 if i2 + 1 < n else i2 + 1 - n
    return (i0, i1, i2, i3), (0.25 * (1.0 + c), 0.25 * (1.0 + sn), 0.25 * (1.0 - c), 0.25 * (1.0 - sn))


@njit(cache=True)
def stencil(X, x0, y0, h, nx, ny, I, W):
    """The delta stencil of points X (n, 2), m, on an (ny, nx) grid:
    I[p, :4] / I[p, 4:] the periodic x / y node indices, W[p, :4] / W[p, 4:]
    their weights. Computing it is most of the cost of a spread or an
    interpolation (two sines, two cosines per point), so a point set used
    several times in a step computes it once."""
    inv_h = 1.0 / h
    for p in range(X.shape[0]):
        ix, wx = _axis((X[p, 0] - x0) * inv_h, nx)
        iy, wy = _axis((X[p, 1] - y0) * inv_h, ny)
        for a in range(4):
            I[p, a] = ix[a]
            I[p, 4 + a] = iy[a]
            W[p, a] = wx[a]
            W[p, 4 + a] = wy[a]


@njit(cache=True)
def spread_stencil(I, W, F, w, out):
    """Add w * F (n, 2) onto out (2, ny, nx) through a precomputed stencil."""
    for p in range(I.shape[0]):
        fx = F[p, 0] * w
        fy = F[p, 1] * w
        for b in range(4):
            j = I[p, 4 + b]
            cy = W[p, 4 + b]
            for a in range(4):
                i = I[p, a]
                c = W[p, a] * cy
                out[0, j, i] += fx * c
                out[1, j, i] += fy * c


@njit(cache=True)
def interpolate_stencil(I, W, u, out):
    """Velocity of u (2, ny, nx) at the stencil's points into out (n, 2)."""
    for p in range(I.shape[0]):
        sx = 0.0
        sy = 0.0
        for b in range(4):
            j = I[p, 4 + b]
            cy = W[p, 4 + b]
            for a in range(4):
                i = I[p, a]
                c = W[p, a] * cy
                sx += u[0, j, i] * c
                sy += u[1, j, i] * c
        out[p, 0] = sx
        out[p, 1] = sy


@njit(cache=True)
def spread(X, F, w, x0, y0, h, out):
    """Add w * F (n, 2) at points X (n, 2), m, onto out (2, ny, nx)."""
    I = np.empty((X.shape[0], 8), np.int64)
    W = np.empty((X.shape[0], 8))
    stencil(X, x0, y0, h, out.shape[2], out.shape[1], I, W)
    spread_stencil(I, W, F, w, out)


@njit(cache=True)
def interpolate(X, u, x0, y0, h, out):
    """Velocity of the field u (2, ny, nx) at points X (n, 2) into out (n, 2)."""
    I = np.empty((X.shape[0], 8), np.int64)
    W = np.empty((X.shape[0], 8))
    stencil(X, x0, y0, h, u.shape[2], u.shape[1], I, W)
    interpolate_stencil(I, W, u, out)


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
