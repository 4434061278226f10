"""How a stage's body force enters the fluid solve: the fluid side of a
coupling (:mod:`sweepib.core.couplings` names which one by ``fluid_mode``).

- :class:`RhsForcing` (``delta``): the forcing callback adds the force
  density into the stage's rhs, which the solve projects.
- :class:`PotentialForcing` (``divergence_free``): the callback fills a
  scalar g (the stream-function spreading of the boundary force) and the
  mean force density fbar; the solve turns g into a discretely
  divergence-free force (one more forward transform) and also makes the new
  velocity's stream function psi and mean (one more inverse transform), from
  which the boundary's velocity is interpolated.

Each keeps its own buffers and plans, and says what a checkpoint must keep.
"""
from __future__ import annotations

import numpy as np
import pyfftw

from ...kernels import fluid as kf


class RhsForcing:
    """The force goes into the rhs; the solve is the plain projection."""

    name = "delta"
    psi = u_mean = None
    h = None   # no stream-function table in the solve's factors

    def __init__(self, grid):
        self.kernel = kf.spectral_solve   # a benchmark may swap in another build of it

    def plan(self, **kw) -> None:
        pass

    def add(self, forcing, rhs) -> bool:
        """Call ``forcing`` on the stage's rhs; returns whether g was filled (never)."""
        forcing(rhs)
        return False

    def solve(self, fluid, tables, with_g: bool) -> None:
        self.kernel(fluid._rhs_hat_r, fluid.gx, fluid.gy, *tables)

    def state(self) -> dict:
        return {}

    def set_state(self, state: dict) -> None:
        pass


class PotentialForcing:
    """The force as the curl of a spread potential; the velocity keeps its
    stream function ``psi`` (ny, nx), m^2/s, and mean ``u_mean`` (2,), m/s."""

    name = "divergence_free"

    def __init__(self, grid):
        ny, nx = grid.shape
        nk = grid.spectral_shape[1]
        self.h = grid.h
        self.psi = pyfftw.zeros_aligned((ny, nx), dtype="float64")
        self.u_mean = np.zeros(2)
        self._fbar = np.zeros(2)
        self._g = pyfftw.zeros_aligned((ny, nx), dtype="float64")
        self._g_hat = pyfftw.zeros_aligned((ny, nk), dtype="complex128")
        self._psi_hat = pyfftw.zeros_aligned((ny, nk), dtype="complex128")

    def plan(self, **kw) -> None:
        self._g_fwd = pyfftw.FFTW(self._g, self._g_hat, axes=(0, 1), direction="FFTW_FORWARD", **kw)
        self._psi_inv = pyfftw.FFTW(self._psi_hat, self.psi, axes=(0, 1), direction="FFTW_BACKWARD", **kw)

    def add(self, forcing, rhs) -> bool:
        """Call ``forcing(g, fbar)`` on zeroed g; returns True (g was filled)."""
        self._g.fill(0.0)
        forcing(self._g, self._fbar)
        return True

    def solve(self, fluid, tables, with_g: bool) -> None:
        """Solve and project, adding g's force if ``with_g``, and make psi and u_mean."""
        if with_g:
            self._g_fwd.execute()
            fluid.fft_count[0] += 1
        kf.potential_solve(fluid._rhs_hat_r, self._g_hat.view(np.float64), self._psi_hat.view(np.float64),
                           fluid.gx, fluid.gy, *tables, fluid._scale, self._fbar, with_g, self.u_mean)
        self._psi_inv.execute()
        fluid.fft_count[1] += 1

    def state(self) -> dict:
        return {"psi": self.psi.copy(), "u_mean": self.u_mean.copy()}

    def set_state(self, state: dict) -> None:
        self.psi[...] = state["psi"]
        self.u_mean[...] = state["u_mean"]


MODES = {m.name: m for m in (RhsForcing, PotentialForcing)}
