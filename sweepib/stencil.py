"""The delta stencil of one Lagrangian point set on a Grid.

A midpoint step spreads the force twice and interpolates once at the same
half-step configuration; computing the kernel weights once per
configuration instead of per use halves the trigonometry of a step
(docs/performance.md). Results are bit-identical to the position-based
``spread`` / ``interpolate`` kernels.
"""
from __future__ import annotations

import numpy as np

from .kernels.delta import interpolate_stencil, spread_stencil, stencil


class PointStencil:
    """Node indices and weights of n points; ``at(X)`` recomputes them.

    Preallocated once: a step allocates nothing here.
    """

    def __init__(self, grid, n: int):
        self.grid = grid
        self.I = np.empty((n, 8), np.int64)
        self.W = np.empty((n, 8))

    def at(self, X) -> "PointStencil":
        g = self.grid
        stencil(X, g.x0, g.y0, g.h, g.nx, g.ny, self.I, self.W)
        return self

    def spread(self, F, w: float, out) -> None:
        """Add w * F (n, 2) onto out (2, ny, nx)."""
        spread_stencil(self.I, self.W, F, w, out)

    def interpolate(self, u, out):
        """out (n, 2) <- u (2, ny, nx) at the points."""
        interpolate_stencil(self.I, self.W, u, out)
        return out
