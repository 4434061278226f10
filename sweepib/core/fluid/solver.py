"""Fluid: FFT projection solver for incompressible Navier-Stokes on a Grid.

    rho (u_t + N(u)) = -grad p + mu lap u + f,   div u = 0

Viscosity is implicit in Fourier space, advection explicit, and the
projection exact for the central-difference divergence. A stage builds its
whole explicit part in real space (``alpha u + beta L_h u + f - rho N``, one
kernel pass), transforms it, solves and projects mode by mode, and
transforms back: the state is u alone, no stored spectrum. The solver owns its
aligned pyFFTW buffers and plans (built once: by default from the plans shipped
with the package, else by FFTW's estimate mode without any wisdom; a measuring
planner's wisdom is kept across runs). One step of
either scheme costs exactly its forward/inverse real transforms of the
(2, ny, nx) velocity plus O(N) kernels; the divergence-free coupling adds one
scalar forward and one inverse transform per stage.
"""
from __future__ import annotations

import logging

import numpy as np
import pyfftw

from ...kernels import fluid as kf
from ..grid import Grid
from . import plans
from .forcing import MODES

log = logging.getLogger(__name__)


class FluidSolver:
    """Velocity state and the two time-stepping stages.

    Parameters
    ----------
    grid : Grid
    rho : float, kg/m^3
    mu : float, Pa s
    advection : bool
        Include the nonlinear term.
    advection_form : str
        ``skew`` (the skew-symmetric central difference) or ``upwind3``
        (third-order upwind, kept to measure the first's grid error).
    threads : int
        FFTW threads. The grid kernels stay serial: row-parallel ones on
        numba's threads gained nothing on 2 cores and, beside FFTW's own
        threads, made a step 6.5-29x slower (docs/studies/threads.md).
    planner : str
        ``shipped``: the plans kept with the package (``SHIPPED_WISDOM``),
        where FFTW takes them for this grid, thread count and CPU, else
        FFTW_ESTIMATE's; or an FFTW planning effort (``FFTW_ESTIMATE``,
        ``FFTW_MEASURE`` ...). Shipped and estimated plans do not depend on
        timing, so a run gives the same bits in every process.
    coupling : str
        The forcing mode (:mod:`.forcing`): ``delta``, forcing callbacks add
        the body force into the stage's rhs; ``divergence_free``, they are
        called as ``forcing(g, fbar)`` and fill the stream-function spreading
        g (ny, nx) and the mean force density fbar (2,), which the solve turns
        into a discretely divergence-free force, and each stage also keeps
        the stream function ``psi`` and mean ``u_mean`` of its velocity.

    Attributes
    ----------
    u : (2, ny, nx) float64, m/s
        Velocity at the current time level.
    u_half : (2, ny, nx) float64, m/s
        Velocity at the last half step (midpoint scheme).
    f : (2, ny, nx) float64, N/m^3
        Body force used when a stage is called without ``forcing``.
    plans : str
        The plans built: ``shipped <hash of the file>``, or the FFTW planner used.
    psi : (ny, nx) float64, m^2/s, and u_mean : (2,) m/s
        (divergence-free coupling only) u = mean + D0-curl of psi for the
        velocity of the last stage; ``None`` otherwise.

    Each stage takes ``forcing``: a callable that adds the body force
    (N/m^3) into the (2, ny, nx) right-hand side it is given. The IB model
    spreads its Lagrangian forces straight into that buffer, so no
    grid-sized force array is cleared or read per step.
    """

    def __init__(self, grid: Grid, rho: float, mu: float, advection: bool = True,
                 threads: int = 1, planner: str = "shipped", coupling: str = "delta",
                 advection_form: str = "skew"):
        self.grid, self.rho, self.mu, self.advection = grid, rho, mu, advection
        ny, nx = grid.shape
        nk = grid.spectral_shape[1]
        real = (2, ny, nx)
        cplx = (2, ny, nk)
        self.u = pyfftw.zeros_aligned(real, dtype="float64")
        self.u_half = pyfftw.zeros_aligned(real, dtype="float64")
        self.f = pyfftw.zeros_aligned(real, dtype="float64")
        self._rhs = pyfftw.zeros_aligned(real, dtype="float64")
        self._rhs_hat = pyfftw.zeros_aligned(cplx, dtype="complex128")
        self._rhs_hat_r = self._rhs_hat.view(np.float64)  # real view for the solve kernel
        if coupling not in MODES:
            raise ValueError(f"coupling {coupling!r}: one of {sorted(MODES)}")
        self.forcing_mode = MODES[coupling](grid)
        self.psi, self.u_mean = self.forcing_mode.psi, self.forcing_mode.u_mean
        self.plans = plans.build(planner, threads, self._plan, grid.shape)
        self._scale = 1.0 / (nx * ny)
        self._stage_rhs = kf.stage_rhs
        if advection_form not in ("skew", "upwind3"):
            raise ValueError(f"advection_form {advection_form!r}: 'skew' or 'upwind3'")
        if advection and advection_form == "upwind3":
            self._stage_rhs = kf.stage_rhs_upwind3
        self.gx, self.gy, self.lamx, self.lamy = grid.symbols()
        self._factors = {}   # (gamma, delta) -> the solve's per-mode tables
        self.fft_count = [0, 0]  # forward, inverse (for the benchmarks)

    def _plan(self, flags: tuple, threads: int) -> None:
        kw = dict(flags=flags + ("FFTW_DESTROY_INPUT",), threads=threads)
        self._fwd = pyfftw.FFTW(self._rhs, self._rhs_hat, axes=(1, 2), direction="FFTW_FORWARD", **kw)
        self._inv = pyfftw.FFTW(self._rhs_hat, self.u, axes=(1, 2), direction="FFTW_BACKWARD", **kw)
        self._inv_half = pyfftw.FFTW(self._rhs_hat, self.u_half, axes=(1, 2), direction="FFTW_BACKWARD", **kw)
        self.forcing_mode.plan(**kw)

    def solve_factors(self, gamma: float, delta: float) -> tuple:
        """The solve kernel's tables for one (gamma, delta): made on a stage's
        first use and kept (a run has two, plus the projection's; a few more
        are kept should a caller change dt, the oldest dropped first)."""
        key = (gamma, delta)
        tables = self._factors.get(key)
        if tables is None:
            if len(self._factors) >= 6:
                del self._factors[next(iter(self._factors))]
            tables = self._factors[key] = kf.solve_factors(self.gx, self.gy, self.lamx, self.lamy,
                                                           gamma, delta, self._scale, self.forcing_mode.h)
        return tables

    def _solve_stage(self, gamma, delta, out_plan, with_g=False):
        """Transform the stage's rhs, solve (gamma - delta L_h) w = rhs and
        project in Fourier space (in place in the transform's output), then
        transform back with ``out_plan``. The forcing mode's solve adds what
        it needs (:mod:`.forcing`: g's force if ``with_g``, psi)."""
        self._forward()
        self.forcing_mode.solve(self, self.solve_factors(gamma, delta), with_g)
        self._inverse(out_plan)

    # ---- state ---------------------------------------------------------------
    def set_velocity(self, u: np.ndarray) -> None:
        """Set u (2, ny, nx), projecting it to be discretely divergence-free."""
        self._rhs[...] = u
        self._solve_stage(1.0, 0.0, self._inv)

    def potential_state(self) -> dict:
        """What a checkpoint must keep besides u to continue bit for bit."""
        return self.forcing_mode.state()

    def set_potential_state(self, state: dict) -> None:
        self.forcing_mode.set_state(state)

    # ---- transforms ----------------------------------------------------------
    def _forward(self):
        self._fwd.execute()
        self.fft_count[0] += 2

    def _inverse(self, plan):
        plan.execute()
        self.fft_count[1] += 2

    # ---- stages ----------------------------------------------------------------
    def _rhs_of(self, ua, forcing, u=None, alpha=0.0, beta=0.0, delta_force=False) -> bool:
        """self._rhs <- alpha u + beta L_h u + f - rho N(ua), the force added
        by the forcing mode (unless ``delta_force``: a delta-kernel callback
        into the rhs); returns whether the mode filled its g instead."""
        self._stage_rhs(ua, ua if u is None else u, self.rho, self.grid.h, self.advection, alpha, beta, self._rhs)
        if forcing is None:
            self._rhs += self.f
        elif delta_force:
            forcing(self._rhs)
        else:
            return self.forcing_mode.add(forcing, self._rhs)
        return False

    def half_step(self, dt: float, forcing=None) -> None:
        """u_half = velocity at t + dt/2 (backward Euler over dt/2) from u."""
        a = 2.0 * self.rho / dt
        self._solve_stage(a, self.mu, self._inv_half, self._rhs_of(self.u, forcing, alpha=a))

    def full_step(self, dt: float, forcing=None) -> None:
        """u <- velocity at t + dt: Crank-Nicolson viscosity, advection at u_half."""
        a, m = self.rho / dt, 0.5 * self.mu
        self._solve_stage(a, m, self._inv, self._rhs_of(self.u_half, forcing, u=self.u, alpha=a, beta=m))

    def euler_step(self, dt: float, forcing=None) -> None:
        """u <- velocity at t + dt, first order: backward-Euler viscosity,
        advection and force at t."""
        a = self.rho / dt
        self._solve_stage(a, self.mu, self._inv, self._rhs_of(self.u, forcing, alpha=a))

    # ---- derived fields (output steps only) -----------------------------------
    def vorticity(self) -> np.ndarray:
        """(ny, nx) vorticity of u, 1/s."""
        out = np.empty(self.grid.shape)
        kf.vorticity(self.u, self.grid.h, out)
        return out

    def pressure(self, forcing=None) -> np.ndarray:
        """(ny, nx) pressure (zero mean), Pa, of the current u and force.

        Solves lap_h p = div_h(f - rho N(u)), the pressure that keeps the
        current state divergence-free. Costs 2 forward + 1 inverse FFT (NumPy,
        outside the step's plans) and is called only when an output asks.
        ``forcing`` adds f into the rhs (a delta-kernel callback, whatever the
        coupling: the divergence-free force has no pressure part).
        """
        self._rhs_of(self.u, forcing, delta_force=True)
        r_hat = np.fft.rfft2(self._rhs, axes=(1, 2))
        h = self.grid.h
        g1 = self.gx[None, :]
        g2 = self.gy[:, None]
        gg = g1 ** 2 + g2 ** 2
        div = 1j * (g1 * r_hat[0] + g2 * r_hat[1]) / h
        with np.errstate(divide="ignore", invalid="ignore"):
            p_hat = np.where(gg > 0, div / (-(gg) / h ** 2), 0.0)
        return np.fft.irfft2(p_hat, s=self.grid.shape)
