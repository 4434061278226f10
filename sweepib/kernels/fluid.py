"""Fluid kernels: real-space right-hand side and the Fourier-space update.

Discrete operators are Peskin's central differences: D0 for gradient and
divergence (Fourier symbol i g / h with g = sin(k h)), the 5-point Laplacian
(symbol lam = -4 (sin^2(kx h/2) + sin^2(ky h/2)) / h^2), and skew-symmetric
advection N(u) = (u.D0 u + D0.(u u)) / 2.
"""
import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def _advection_at(u, out, s, j, jp, jm, i, ip, im):
    ux = u[0, j, i]
    uy = u[1, j, i]
    uxe = u[0, j, ip]
    uxw = u[0, j, im]
    uyn = u[1, jp, i]
    uys = u[1, jm, i]
    for c in range(2):
        qe = u[c, j, ip]
        qw = u[c, j, im]
        qn = u[c, jp, i]
        qs = u[c, jm, i]
        adv = ux * (qe - qw) + uy * (qn - qs) + (uxe * qe - uxw * qw) + (uyn * qn - uys * qs)
        out[c, j, i] = -s * adv


def _advection_rhs(u, rho, h, with_advection, out):
    """out = -rho N(u); fields (2, ny, nx), periodic (zero without advection).

    The wrap-around columns are done apart from the interior, so the
    interior loop has no index tests (1.15-1.35x faster).
    """
    ny, nx = u.shape[1], u.shape[2]
    if not with_advection:
        out[...] = 0.0
        return
    s = rho * 0.25 / h  # 1/2 (skew form) * 1/(2h) (central difference)
    for j in prange(ny):
        jp = j + 1 if j < ny - 1 else 0
        jm = j - 1 if j > 0 else ny - 1
        _advection_at(u, out, s, j, jp, jm, 0, 1, nx - 1)
        for i in range(1, nx - 1):
            _advection_at(u, out, s, j, jp, jm, i, i + 1, i - 1)
        _advection_at(u, out, s, j, jp, jm, nx - 1, 0, nx - 2)


def _spectral_update(r, u, lamx, lamy, gx, gy, alpha, beta, gamma, delta, scale, store):
    """Helmholtz solve and exact discrete projection, mode by mode, in place.

    With lam = lamx[i] + lamy[j] (the Laplacian symbol),
    w = ((alpha + beta lam) u_hat + r_hat) / (gamma - delta lam), then
    w -= g (g . w) / |g|^2 (nothing where g = 0). Overwrites r_hat with
    scale * w (the inverse FFT's input, which FFTW destroys) and, if
    ``store``, u_hat with w.

    r, u are float64 views of the (2, ny, nx//2 + 1) complex arrays, shape
    (2, ny, 2 (nx//2 + 1)), so each mode's real and imaginary parts are
    handled by the same real factors. The factors are recomputed from the
    1-D symbols rather than read from (ny, nx//2+1) tables: the update is
    memory-bound, and three fewer mode-sized streams make it 1.4-1.6x
    faster (docs/performance.md).
    """
    ny, nk = r.shape[1], r.shape[2] // 2
    for j in prange(ny):
        g2 = gy[j]
        ly = lamy[j]
        for i in range(nk):
            lam = lamx[i] + ly
            b = 1.0 / (gamma - delta * lam)
            a = (alpha + beta * lam) * b
            g1 = gx[i]
            gg = g1 * g1 + g2 * g2
            inv_gg = 1.0 / gg if gg > 0.0 else 0.0
            for q in range(2):
                k = 2 * i + q
                wx = a * u[0, j, k] + b * r[0, j, k]
                wy = a * u[1, j, k] + b * r[1, j, k]
                proj = (g1 * wx + g2 * wy) * inv_gg
                wx -= g1 * proj
                wy -= g2 * proj
                r[0, j, k] = scale * wx
                r[1, j, k] = scale * wy
                if store:
                    u[0, j, k] = wx
                    u[1, j, k] = wy


# Each kernel twice: serial (prange runs as range), and row-parallel for a
# run that asks for more than one thread (same results: no reductions).
advection_rhs = njit(cache=True)(_advection_rhs)
advection_rhs_parallel = njit(cache=True, parallel=True)(_advection_rhs)
spectral_update = njit(cache=True)(_spectral_update)
spectral_update_parallel = njit(cache=True, parallel=True)(_spectral_update)


@njit(cache=True)
def vorticity(u, h, out):
    """out (ny, nx) = D0x uy - D0y ux, 1/s."""
    ny, nx = u.shape[1], u.shape[2]
    s = 0.5 / h
    for j in range(ny):
        jp = j + 1 if j < ny - 1 else 0
        jm = j - 1 if j > 0 else ny - 1
        for i in range(nx):
            ip = i + 1 if i < nx - 1 else 0
            im = i - 1 if i > 0 else nx - 1
            out[j, i] = s * ((u[1, j, ip] - u[1, j, im]) - (u[0, jp, i] - u[0, jm, i]))


# ---------------------------------------------------------------------------
# NumPy references
# ---------------------------------------------------------------------------

def _d0(q, axis, h):
    return (np.roll(q, -1, axis) - np.roll(q, 1, axis)) / (2 * h)


def advection_rhs_reference(u, rho, h, with_advection=True):
    if not with_advection:
        return np.zeros_like(u)
    ux, uy = u
    out = np.empty_like(u)
    for c in range(2):
        q = u[c]
        conv = ux * _d0(q, 1, h) + uy * _d0(q, 0, h)
        div = _d0(ux * q, 1, h) + _d0(uy * q, 0, h)
        out[c] = -rho * 0.5 * (conv + div)
    return out


def spectral_update_reference(r_hat, u_hat, gx, gy, lamx, lamy, alpha, beta, gamma, delta):
    lam = lamx[None, :] + lamy[:, None]
    w = ((alpha + beta * lam) * u_hat + r_hat) / (gamma - delta * lam)
    g1 = np.broadcast_to(gx[None, :], lam.shape)
    g2 = np.broadcast_to(gy[:, None], lam.shape)
    gg = g1 ** 2 + g2 ** 2
    proj = np.where(gg > 0, (g1 * w[0] + g2 * w[1]) / np.where(gg > 0, gg, 1.0), 0.0)
    return np.stack([w[0] - g1 * proj, w[1] - g2 * proj])


def vorticity_reference(u, h):
    return _d0(u[1], 1, h) - _d0(u[0], 0, h)


@njit(cache=True)
def max_speed(u):
    """max |u| over the grid, m/s; NaN if any component is NaN."""
    m = 0.0
    for j in range(u.shape[1]):
        for i in range(u.shape[2]):
            s = u[0, j, i] * u[0, j, i] + u[1, j, i] * u[1, j, i]
            if s > m or s != s:
                m = s
                if s != s:
                    return np.nan
    return np.sqrt(m)
