"""Model: the coupled fluid-structure state and one time step. No files."""
from __future__ import annotations

import numpy as np

from ..mechanisms import get_mechanism
from .couplings import get_coupling
from .fluid import FluidSolver
from .forces import BeamForce, SpringForce, TargetForce
from .grid import Grid
from .stencil import PointStencil
from .structure import racetrack
from .timestep import STEEP_SLOPE, StepLaw, choose_dt, effective_stiffness


class Model:
    """Arrays of one run and ``step()`` (Peskin's two-stage midpoint scheme,
    or first-order ``euler`` when the scene asks for it).

    Attributes
    ----------
    X : (n, 2) float64, m
        Boundary positions at time ``t``.
    U_half : (n, 2) float64, m/s
        Boundary velocity used in the last step.
    t : float, s
    dt : float, s
    """

    def __init__(self, scene):
        self.scene = scene
        self.scheme = scene.time.scheme
        self.grid = Grid.from_spec(scene.grid)
        sp = scene.structure
        self.structure = st = racetrack(sp, self.grid.h, pericardium=scene.pericardium)
        self.coupling = get_coupling(scene.solver.coupling, scene.solver.delta_kernel)
        self.fluid = FluidSolver(self.grid, scene.fluid.rho, scene.mu, scene.fluid.advection,
                                 threads=scene.solver.fft_threads, planner=scene.solver.fft_planner,
                                 coupling=self.coupling.fluid_mode, advection_form=scene.fluid.advection_form)
        self.forces = [TargetForce(st.rigid, st.X0[st.rigid], st.rigid_k)]
        if sp.k_spring > 0:
            self.forces.append(SpringForce(st.springs, st.spring_rest, sp.k_spring, st.ds))
        if sp.k_beam > 0:
            self.forces.append(BeamForce(st.beams, st.beam_C0, sp.k_beam, st.ds))
        self.mechanism = mech = get_mechanism(scene.mechanism.name)(scene, st)
        self.forces += mech.forces
        tethered = np.concatenate([f.idx for f in self.forces if f.name == "target"])
        self.step_law = StepLaw(self.grid.h, st.ds, self.coupling.law_weights, tethered,
                                mech.moves_whole_wall or mech.max_slope > STEEP_SLOPE)
        self.k_eff = effective_stiffness(self.forces, self.step_law)
        self.dt, self.steps_per_sample = choose_dt(scene, self.k_eff)
        self.t = 0.0
        self.step_count = 0
        n = st.n
        self.X = st.X0.copy()
        self.X_half = np.empty((n, 2))
        self.U = np.zeros((n, 2))
        self.U_half = np.zeros((n, 2))
        self.F = np.zeros((n, 2))
        self._dX = np.zeros((n, 2))
        self._at_X = self.coupling.stencil(self.grid, n)      # of X (and of X_half: _at_half)
        self._at_half = self.coupling.stencil(self.grid, n)
        self._force_half = self.coupling.forcing(self.F, st.ds, self.grid, self._at_half)
        self._force_now = self.coupling.forcing(self.F, st.ds, self.grid, self._at_X)
        # the pressure output always spreads with the delta callback
        self._force_now_delta = self.coupling.spread_forcing(self.F, st.ds, self.grid, self._at_X)
        self.tracers = None
        self.mechanism.update(0.0, self.X)

    # ---- pieces of a step ---------------------------------------------------
    def compute_forces(self, X, t) -> None:
        """F <- force per unit length (N/m^2) on configuration X at time t."""
        self.mechanism.update(t, X)
        self.F[...] = 0.0
        for force in self.forces:
            force.apply(X, self.F)

    def _velocity_at(self, st, u, out):
        """Boundary velocity through stencil ``st`` from the fluid's last stage
        (velocity ``u``, or its stream function under the divergence-free coupling)."""
        return self.coupling.velocity(st, self.fluid, u, out)

    # ---- the step -----------------------------------------------------------
    def step(self) -> None:
        """Advance fluid, structure and tracers from t to t + dt."""
        if self.scheme == "euler":
            self._step_euler()
        else:
            self._step_midpoint()
        self.step_count += 1
        self.t = self.step_count * self.dt

    def _step_midpoint(self):
        dt, fl = self.dt, self.fluid
        tracers = self.tracers is not None
        if tracers:
            P_half = np.multiply(self._at_tr.at(self.tracers).interpolate(fl.u, self._UT), 0.5 * dt,
                                 out=self._P_half)
            P_half += self.tracers
        self._velocity_at(self._at_X.at(self.X), fl.u, self.U)
        np.multiply(self.U, 0.5 * dt, out=self.X_half)
        self.X_half += self.X
        self._at_half.at(self.X_half)
        self.compute_forces(self.X_half, self.t + 0.5 * dt)
        fl.half_step(dt, self._force_half)
        self._velocity_at(self._at_half, fl.u_half, self.U_half)
        if tracers:
            self.tracers += np.multiply(self._at_tr.at(P_half).interpolate(fl.u_half, self._UT), dt, out=self._UT)
        fl.full_step(dt, self._force_half)
        self.X += np.multiply(self.U_half, dt, out=self._dX)

    def _step_euler(self):
        dt, fl = self.dt, self.fluid
        self._velocity_at(self._at_X.at(self.X), fl.u, self.U_half)
        if self.tracers is not None:
            self.tracers += np.multiply(self._at_tr.at(self.tracers).interpolate(fl.u, self._UT), dt, out=self._UT)
        self.compute_forces(self.X, self.t)
        fl.euler_step(dt, self._force_now)
        self.X += np.multiply(self.U_half, dt, out=self._dX)

    def pressure(self) -> np.ndarray:
        """(ny, nx) pressure, Pa, at the current state (output steps only)."""
        self.compute_forces(self.X, self.t)
        self._at_X.at(self.X)
        return self.fluid.pressure(self._force_now_delta)

    # ---- passive tracers (only when an output asks for them) -----------------
    def add_tracers(self, P) -> None:
        """Start passive tracers at P (n_tr, 2), m."""
        self.tracers = np.array(P, float)
        self._UT = np.zeros_like(self.tracers)
        self._P_half = np.zeros_like(self.tracers)
        self._at_tr = PointStencil(self.grid, len(self.tracers))
