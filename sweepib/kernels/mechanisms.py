"""Kernels the prescribed mechanisms call every step (no allocation)."""
import math

import numpy as np
from numba import njit


BUMPS = {"cosine": 1, "cos4": 2}   # scene name -> max_bump's power


@njit(cache=True)
def max_bump(s, center, width, amplitude, power, out):
    """out = max(out, amplitude * g(s - center)) with the bump
    g(x) = ((1 + cos(2 pi x / width)) / 2)^power on |x| <= width / 2:
    power 1 the cosine bump (C1: its curvature jumps at the edges),
    power 2 cos^4 (C3: its fourth derivative stays bounded)."""
    half = 0.5 * width
    k = 2.0 * math.pi / width
    for i in range(s.shape[0]):
        x = s[i] - center
        if -half <= x <= half:
            g = 0.5 * (1.0 + math.cos(k * x))
            v = amplitude * (g if power == 1 else g ** power)
            if v > out[i]:
                out[i] = v


def bump_slope(width, power):
    """Largest |g'| of max_bump's bump: (pi / width) 2p cos^(2p-1) sin at
    tan^2 = 1 / (2p - 1) (g = cos^(2p)(pi x / width)); pi / width for the
    cosine bump, 3 sqrt(3) / 4 times that for cos^4."""
    theta = math.atan(1.0 / math.sqrt(2 * power - 1))
    return math.pi / width * 2 * power * math.cos(theta) ** (2 * power - 1) * math.sin(theta)


def max_bump_reference(s, center, width, amplitude, power, out):
    x = np.asarray(s) - center
    g = np.where(np.abs(x) <= 0.5 * width, 0.5 * (1 + np.cos(2 * np.pi * x / width)), 0.0)
    return np.maximum(out, amplitude * g ** power)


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
