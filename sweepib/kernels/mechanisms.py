"""Kernels the prescribed mechanisms call every step (no allocation)."""
import math

import numpy as np
from numba import njit


@njit(cache=True)
def max_bump(s, center, width, amplitude, out):
    """out = max(out, amplitude * g(s - center)) with the cosine bump
    g(x) = (1 + cos(2 pi x / width)) / 2 on |x| <= width / 2."""
    half = 0.5 * width
    k = 2.0 * math.pi / width
    for i in range(s.shape[0]):
        x = s[i] - center
        if -half <= x <= half:
            v = amplitude * 0.5 * (1.0 + math.cos(k * x))
            if v > out[i]:
                out[i] = v


def max_bump_reference(s, center, width, amplitude, out):
    x = np.asarray(s) - center
    g = np.where(np.abs(x) <= 0.5 * width, 0.5 * (1 + np.cos(2 * np.pi * x / width)), 0.0)
    return np.maximum(out, amplitude * g)


@njit(cache=True)
def conserve_area(a, window, amplitude):
    """Make the displacements a (toward the centreline) sum to zero, in place:
    a -= beta * window * (1 - a / amplitude). The compensation vanishes
    where a reaches the full amplitude (the crest keeps the requested
    contraction) and where the window does (the section's ends)."""
    total = 0.0
    weight = 0.0
    for i in range(a.shape[0]):
        total += a[i]
        weight += window[i] * (1.0 - a[i] / amplitude)
    if weight <= 0.0:
        return
    beta = total / weight
    for i in range(a.shape[0]):
        a[i] -= beta * window[i] * (1.0 - a[i] / amplitude)


def conserve_area_reference(a, window, amplitude):
    p = window * (1 - a / amplitude)
    return a - a.sum() / p.sum() * p
