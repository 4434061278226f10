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
