"""Lagrangian force kernels. All accumulate force per unit length into F (n, 2).

Units (2D, per unit depth): X in m, F in N/m^2.

* target:  F_i += k_i (Y_i - X_i)                       k in N/m^3
* spring:  tension T = k (l / l0 - 1) on segment (i, j), F_i += T e / ds,
           F_j -= T e / ds, e = (X_j - X_i) / l         k in N/m
* beam:    C = X_p - 2 X_c + X_m - C0 on triple (m, c, p); energy
           k / 2 sum |C|^2 / ds^3, F = -dE/dX / ds       k in N m
* muscle:  F_i += k (l - l0) e, F_j -= k (l - l0) e      k in N/m^3, per pair

Springs, beams and muscles are differences of pair/triple terms, so their
net force is zero to round-off; springs and beams vanish at rest.
"""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def target_force(X, idx, Y, k, F):
    for n in range(idx.shape[0]):
        i = idx[n]
        F[i, 0] += k[n] * (Y[n, 0] - X[i, 0])
        F[i, 1] += k[n] * (Y[n, 1] - X[i, 1])


@njit(cache=True)
def spring_force(X, pairs, rest, k, inv_ds, F):
    for n in range(pairs.shape[0]):
        i = pairs[n, 0]
        j = pairs[n, 1]
        dx = X[j, 0] - X[i, 0]
        dy = X[j, 1] - X[i, 1]
        length = math.sqrt(dx * dx + dy * dy)
        t = k * (length / rest[n] - 1.0) * inv_ds / length
        F[i, 0] += t * dx
        F[i, 1] += t * dy
        F[j, 0] -= t * dx
        F[j, 1] -= t * dy


@njit(cache=True)
def beam_force(X, triples, C0, k, inv_ds4, F):
    for n in range(triples.shape[0]):
        m = triples[n, 0]
        c = triples[n, 1]
        p = triples[n, 2]
        cx = (X[p, 0] - 2.0 * X[c, 0] + X[m, 0] - C0[n, 0]) * k * inv_ds4
        cy = (X[p, 1] - 2.0 * X[c, 1] + X[m, 1] - C0[n, 1]) * k * inv_ds4
        F[m, 0] -= cx
        F[m, 1] -= cy
        F[c, 0] += 2.0 * cx
        F[c, 1] += 2.0 * cy
        F[p, 0] -= cx
        F[p, 1] -= cy


@njit(cache=True)
def muscle_force(X, pairs, rest, k, F):
    for n in range(pairs.shape[0]):
        kn = k[n]
        if kn == 0.0:
            continue
        i = pairs[n, 0]
        j = pairs[n, 1]
        dx = X[j, 0] - X[i, 0]
        dy = X[j, 1] - X[i, 1]
        length = math.sqrt(dx * dx + dy * dy)
        t = kn * (length - rest[n]) / length
        F[i, 0] += t * dx
        F[i, 1] += t * dy
        F[j, 0] -= t * dx
        F[j, 1] -= t * dy


@njit(cache=True)
def net_force(F, out):
    """out (2,) <- the sum of F (n, 2) over the points, in point order (as
    NumPy's F.sum(axis=0), which costs 15-20 us for a few thousand points
    against 1 us here: the divergence-free coupling needs it twice a step)."""
    sx = 0.0
    sy = 0.0
    for p in range(F.shape[0]):
        sx += F[p, 0]
        sy += F[p, 1]
    out[0] = sx
    out[1] = sy


# ---------------------------------------------------------------------------
# NumPy references
# ---------------------------------------------------------------------------

def target_force_reference(X, idx, Y, k):
    F = np.zeros_like(X)
    np.add.at(F, idx, k[:, None] * (Y - X[idx]))
    return F


def spring_force_reference(X, pairs, rest, k, ds):
    F = np.zeros_like(X)
    d = X[pairs[:, 1]] - X[pairs[:, 0]]
    length = np.linalg.norm(d, axis=1)
    t = (k * (length / rest - 1.0) / ds / length)[:, None] * d
    np.add.at(F, pairs[:, 0], t)
    np.add.at(F, pairs[:, 1], -t)
    return F


def beam_force_reference(X, triples, C0, k, ds):
    F = np.zeros_like(X)
    m, c, p = triples.T
    C = (X[p] - 2 * X[c] + X[m] - C0) * k / ds ** 4
    np.add.at(F, m, -C)
    np.add.at(F, c, 2 * C)
    np.add.at(F, p, -C)
    return F


def muscle_force_reference(X, pairs, rest, k):
    F = np.zeros_like(X)
    d = X[pairs[:, 1]] - X[pairs[:, 0]]
    length = np.linalg.norm(d, axis=1)
    t = (k * (length - rest) / length)[:, None] * d
    np.add.at(F, pairs[:, 0], t)
    np.add.at(F, pairs[:, 1], -t)
    return F
