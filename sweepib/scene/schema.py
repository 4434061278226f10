"""The scene's schema: one frozen dataclass per section, and the Scene that
holds them with its derived quantities (viscosity from Wo, U = d/T) and its
digest. Units are SI (m, s, kg) unless a field's doc says otherwise."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field, fields
from typing import Any

import yaml

from .fields import INF, choice, flag, ranged

# The digest's version. Version 1: the keys of the first kept results, always
# hashed. Version 2: every key added since (its field says ``since=2``), hashed
# only when set away from its default; a new key takes ``since=DIGEST_VERSION``.
DIGEST_VERSION = 2


@dataclass(frozen=True)
class GridSpec:
    """Periodic Eulerian box. The box is centred on the loop's centre (less ``shift_y`` cells)."""

    nx: int = ranged(256, 8, 8192, doc="cells along x")
    ny: int = ranged(256, 8, 8192, doc="cells along y")
    lx: float = ranged(5.0e-4, 0, 1.0, lo_open=True, doc="box width, m")
    ly: float = ranged(5.0e-4, 0, 1.0, lo_open=True, doc="box height, m")
    shift_y: float = ranged(0.0, 0, 1, hi_open=True,
                        doc="box moved down by this fraction of a cell, so the loop's walls sit that much "
                            "higher in their cells (docs/studies/placement.md)",
                        study="moves u_mean by 15-41 % on 128 x 80: a measure of the placement error, not a "
                              "setting (docs/studies/placement.md, docs/studies/uncertainty.md)", since=2)

    @property
    def h(self) -> float:
        return self.lx / self.nx


@dataclass(frozen=True)
class FluidSpec:
    """Fluid properties. Give exactly one of ``mu`` and ``wo``.

    With ``wo`` the viscosity is mu = rho d^2 (2 pi f) / Wo^2 (Womersley
    number on the tube diameter d and the beat frequency f).
    """

    rho: float = ranged(1025.0, 0, INF, lo_open=True, doc="density, kg/m^3")
    mu: float | None = ranged(None, 0, INF, lo_open=True, doc="dynamic viscosity, Pa s")
    wo: float | None = ranged(1.0, 0, 100, lo_open=True, doc="Womersley number")
    advection: bool = flag(True, "include u.grad u",
                           study="off moves peristalsis at Wo = 8 by less than the grid does: not what keeps "
                                 "it from converging (docs/studies/wo8_ladder.md)")
    advection_form: str = choice("skew", ("skew", "upwind3"),
                             doc="u.grad u as the skew-symmetric central difference, or third-order upwind "
                                 "(a second form to measure the first's grid error against, docs/studies/wo8_ladder.md)",
                             study="upwind3 measured the skew form's grid error on the Wo = 8 ladder "
                                   "(docs/studies/wo8_ladder.md)", since=2)


@dataclass(frozen=True)
class StructureSpec:
    """Racetrack geometry and elastic constants.

    Stiffness units (2D, per unit depth): ``k_target`` and ``k_pericardium``
    N/m^3 (force per unit wall length per unit displacement), ``k_spring`` N/m
    (wall tension per unit strain), ``k_beam`` N m (bending stiffness).
    """

    diameter: float = ranged(3.5e-5, 0, INF, lo_open=True, doc="tube diameter d, m")
    r_outer: float = ranged(1.0e-4, 0, INF, lo_open=True, doc="outer radius R1 of the bends, m")
    length: float = ranged(2.5e-4, 0, INF, lo_open=True, doc="straight tube length L, m")
    ds_factor: float = ranged(0.5, 0, 1, lo_open=True, doc="boundary spacing ds / h (ds <= h)")
    wall_offset: float = ranged(0.0, 0, 2, doc="walls placed this many cells h outside the nominal tube, "
                                            "so its hydrodynamic diameter is d (docs/studies/wall_offset.md)",
                                study="does not pay on the presets' grids (docs/studies/wall_offset.md)", since=2)
    k_target: float = ranged(1.0e7, 0, INF, doc="tether stiffness, N/m^3")
    k_spring: float = ranged(5.6e-7, 0, INF, doc="wall stretching stiffness, N/m")
    k_beam: float = ranged(1.0e-17, 0, INF, doc="wall bending stiffness, N m")
    prestrain: float = ranged(0.0, 0, 0.5, hi_open=True,
                          doc="wall springs rest at (1 - prestrain) x their initial length (pre-tension)")
    contraction: float = ranged(0.8, 0, 0.95, lo_open=True, doc="peak contraction fraction c")
    pericardium: bool | None = flag(None, "tethered sac around the heart section; null = the mechanism's default")
    pericardium_gap: float = ranged(0.7, 0, 5, lo_open=True, doc="pericardium gap / d")
    k_pericardium: float | None = ranged(None, 0, INF, doc="pericardium tether stiffness (null = k_target)")
    elastic_margin: int = ranged(4, 2, 1000, doc="points into the rigid tube that keep springs/beams")
    elastic_everywhere: bool = flag(False, "springs/beams round the whole of both walls, not only the heart "
                                           "(measures that skip)")


@dataclass(frozen=True)
class TimeSpec:
    frequency: float = ranged(1.0, 0, 1000, lo_open=True, doc="beat frequency f, Hz")
    periods: float = ranged(8.0, 0, 1000, lo_open=True, doc="simulated periods (may be fractional)")
    dt: float | str = ranged("auto", 0, 1, lo_open=True, choices=("auto",), doc="time step, s, or 'auto'")
    dt_safety: float = ranged(0.6, 0, 1, lo_open=True, doc="fraction of the measured stable dt used by 'auto'")
    scheme: str = choice("midpoint", ("midpoint", "euler"), doc="time stepper",
                         study="euler costs half a midpoint step but diverges at 0.3-0.6 of its stable step, so "
                               "at equal stability it costs more (docs/studies/accuracy.md)")
    early_stop: float | None = ranged(None, 0, 1, lo_open=True,
                                  doc="stop once the change of the per-period mean of u/U still to come "
                                      "(u_drift: geometric series of its last two changes) is below this "
                                      "fraction (null: run all periods)")
    min_periods: int = ranged(2, 2, 1000, doc="complete periods before early_stop may act (it needs 3)")


@dataclass(frozen=True)
class OutputSpec:
    samples_per_period: int = ranged(40, 1, 100000, doc="output cadence")
    section: str = choice("top", ("top", "left", "right"),
                      doc="rigid cross-section where u/U is measured: top tube middle, or a bend")
    section_points: int = ranged(16, 2, 1000, doc="sample points across the section")
    boundary: bool = flag(True, "write boundary positions")
    fields: tuple = choice((), ("vorticity", "pressure", "tracers"), "optional fields")
    snapshots_per_period: int = ranged(4, 1, 1000, doc="cadence of optional fields")
    n_tracers: int = ranged(2000, 1, 10 ** 7, doc="passive tracers (when 'tracers' is asked)")
    seed: int = ranged(0, 0, 2 ** 31, doc="tracer seed")


@dataclass(frozen=True)
class MonitorSpec:
    """Stop criteria that turn numerical failure into a result."""

    every: int = ranged(5, 1, 10000, doc="check every N steps")
    cfl_max: float = ranged(0.5, 0, INF, lo_open=True, doc="max |u| dt / h")
    move_max: float = ranged(0.5, 0, INF, lo_open=True, doc="max boundary move per step / h")
    tether_max: float = ranged(0.05, 0, INF, lo_open=True, doc="rigid-wall drift / d that stops the run")
    tether_ok: float = ranged(0.01, 0, INF, lo_open=True,
                          doc="rigid-wall drift / d above which a finished run is flagged (attr tether_ok = 0; "
                              "driven walls' lag from their targets likewise: drive_ok = 0)")


@dataclass(frozen=True)
class SolverSpec:
    fft_threads: int = ranged(1, 1, 64, doc="FFTW threads of one run (the grid kernels are serial: docs/studies/threads.md)")
    fft_planner: str = choice("shipped", ("shipped", "FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT"),
                          doc="FFTW's plans: shipped = those measured once for the presets' and ladders' grids, kept "
                              "with the package, where FFTW takes them for the run's grid, threads and CPU "
                              "(else ESTIMATE's; the run's attr fft_plans says which). Shipped and ESTIMATE "
                              "plans do not depend on timing, so a run gives the same bits in every process; "
                              "MEASURE and PATIENT time candidate plans and pick differently from process to "
                              "process (docs/studies/planner.md)")
    coupling: str = choice("delta", ("delta", "divergence_free"),
                       doc="fluid-boundary coupling: delta-kernel interpolation and spreading, or the walls "
                           "moved by the curl of an interpolated stream function (continuously "
                           "divergence-free: the lumen keeps its area) with the adjoint spreading; "
                           "docs/studies/coupling.md")
    delta_kernel: str = choice("cosine", ("cosine", "three_point"),
                           doc="the delta coupling's kernel: the model's 4-point cosine one (docs/guide/model.md) "
                               "or Roma et al.'s 3-point one (docs/studies/kernel.md); the divergence-free coupling "
                               "always uses Peskin's 4-point kernel", since=2)


@dataclass(frozen=True)
class MechanismSpec:
    """A registered mechanism by name plus its own validated parameters."""

    name: str = "peristalsis"
    params: Any = None  # the mechanism's own frozen dataclass


@dataclass(frozen=True)
class Scene:
    grid: GridSpec = field(default_factory=GridSpec)
    fluid: FluidSpec = field(default_factory=FluidSpec)
    structure: StructureSpec = field(default_factory=StructureSpec)
    mechanism: MechanismSpec = field(default_factory=MechanismSpec)
    time: TimeSpec = field(default_factory=TimeSpec)
    outputs: OutputSpec = field(default_factory=OutputSpec)
    monitor: MonitorSpec = field(default_factory=MonitorSpec)
    solver: SolverSpec = field(default_factory=SolverSpec)

    # ---- derived quantities -------------------------------------------------
    @property
    def period(self) -> float:
        return 1.0 / self.time.frequency

    @property
    def mu(self) -> float:
        """Dynamic viscosity, Pa s (from ``wo`` when ``mu`` is not given)."""
        if self.fluid.mu is not None:
            return self.fluid.mu
        d, f = self.structure.diameter, self.time.frequency
        return self.fluid.rho * d * d * 2 * math.pi * f / self.fluid.wo ** 2

    @property
    def wo(self) -> float:
        d, f = self.structure.diameter, self.time.frequency
        return d * math.sqrt(2 * math.pi * f * self.fluid.rho / self.mu)

    @property
    def U(self) -> float:
        """Velocity scale d / T, m/s."""
        return self.structure.diameter * self.time.frequency

    @property
    def pericardium(self) -> bool:
        if self.structure.pericardium is not None:
            return self.structure.pericardium
        from ..mechanisms import get_mechanism
        return get_mechanism(self.mechanism.name).pericardium_default

    # ---- conversions ------------------------------------------------------
    def to_dict(self) -> dict:
        out = {}
        for f in fields(self):
            sub = getattr(self, f.name)
            if f.name == "mechanism":
                d = {"name": sub.name}
                d.update(dataclasses.asdict(sub.params) if sub.params is not None else {})
            else:
                d = dataclasses.asdict(sub)
            out[f.name] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}
        return out

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False)

    def digest(self) -> str:
        """Stable hash of the fully resolved scene (identifies results), at
        digest version :data:`DIGEST_VERSION`: the keys of version 1 always
        enter it, a key added later (its field's ``since``) only when set away
        from its default, so the results kept before it keep their identity."""
        d = self.to_dict()
        for section, spec in self._specs():
            for f in fields(spec):
                default = list(f.default) if isinstance(f.default, tuple) else f.default
                if f.metadata.get("since", 1) > 1 and d[section].get(f.name) == default:
                    del d[section][f.name]
        blob = json.dumps(d, sort_keys=True, default=repr)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def _specs(self):
        """(section name, its dataclass) for every section; the mechanism's is its parameters."""
        for f in fields(self):
            sub = getattr(self, f.name)
            spec = sub.params if f.name == "mechanism" else sub
            if spec is not None:
                yield f.name, spec

    def replace(self, **overrides) -> "Scene":
        """A new scene with dotted-key overrides (``replace(**{"fluid.wo": 2})``)."""
        from .load import apply_overrides, scene_from_dict
        return scene_from_dict(apply_overrides(self.to_dict(), overrides))
