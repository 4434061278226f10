"""Scene: the complete, validated description of one run.

A scene is a tree of frozen dataclasses. It holds no arrays. It is built from
YAML (optionally on top of a ``base:`` file), from dotted overrides such as
``fluid.wo=2``, or from the ``scene`` attribute of a result file, and it
round-trips to all three. Every field is checked when the scene is built:
unknown keys, wrong types and out-of-range values raise
:class:`~sweepib.errors.SceneError` naming the dotted key, the value and the
allowed range.

Units are SI (m, s, kg) unless a field's docstring says otherwise.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

from .errors import SceneError

INF = math.inf


def _f(default, lo=-INF, hi=INF, lo_open=False, hi_open=False, doc=""):
    """A float/int field with an allowed range."""
    return field(default=default, metadata=dict(range=(lo, hi, lo_open, hi_open), doc=doc))


def _c(default, choices, doc=""):
    """A field restricted to a set of choices."""
    return field(default=default, metadata=dict(choices=tuple(choices), doc=doc))


@dataclass(frozen=True)
class GridSpec:
    """Periodic Eulerian box. The box is centred on the loop's centre (less ``shift_y`` cells)."""

    nx: int = _f(256, 8, 8192, doc="cells along x")
    ny: int = _f(256, 8, 8192, doc="cells along y")
    lx: float = _f(5.0e-4, 0, 1.0, lo_open=True, doc="box width, m")
    ly: float = _f(5.0e-4, 0, 1.0, lo_open=True, doc="box height, m")
    shift_y: float = _f(0.0, 0, 1, hi_open=True,
                        doc="box moved down by this fraction of a cell, so the loop's walls sit that much "
                            "higher in their cells (docs/placement.md)")

    @property
    def h(self) -> float:
        return self.lx / self.nx


@dataclass(frozen=True)
class FluidSpec:
    """Fluid properties. Give exactly one of ``mu`` and ``wo``.

    With ``wo`` the viscosity is mu = rho d^2 (2 pi f) / Wo^2 (Womersley
    number on the tube diameter d and the beat frequency f).
    """

    rho: float = _f(1025.0, 0, INF, lo_open=True, doc="density, kg/m^3")
    mu: float | None = _f(None, 0, INF, lo_open=True, doc="dynamic viscosity, Pa s")
    wo: float | None = _f(1.0, 0, 100, lo_open=True, doc="Womersley number")
    advection: bool = field(default=True, metadata=dict(doc="include u.grad u"))
    advection_form: str = _c("skew", ("skew", "upwind3"),
                             doc="u.grad u as the skew-symmetric central difference, or third-order upwind "
                                 "(a second form to measure the first's grid error against, docs/wo8_ladder.md)")


# Scene keys added after results were kept, with the default that leaves a
# scene's digest as it was before the key existed.
_LATER_KEYS = {("structure", "wall_offset"): 0.0, ("solver", "delta_kernel"): "cosine",
               ("grid", "shift_y"): 0.0, ("fluid", "advection_form"): "skew", ("mechanism", "bump"): "cosine"}


@dataclass(frozen=True)
class StructureSpec:
    """Racetrack geometry and elastic constants.

    Stiffness units (2D, per unit depth): ``k_target`` and ``k_pericardium``
    N/m^3 (force per unit wall length per unit displacement), ``k_spring`` N/m
    (wall tension per unit strain), ``k_beam`` N m (bending stiffness).
    """

    diameter: float = _f(3.5e-5, 0, INF, lo_open=True, doc="tube diameter d, m")
    r_outer: float = _f(1.0e-4, 0, INF, lo_open=True, doc="outer radius R1 of the bends, m")
    length: float = _f(2.5e-4, 0, INF, lo_open=True, doc="straight tube length L, m")
    ds_factor: float = _f(0.5, 0, 1, lo_open=True, doc="boundary spacing ds / h (ds <= h)")
    wall_offset: float = _f(0.0, 0, 2, doc="walls placed this many cells h outside the nominal tube, "
                                            "so its hydrodynamic diameter is d (docs/wall_offset.md)")
    k_target: float = _f(1.0e7, 0, INF, doc="tether stiffness, N/m^3")
    k_spring: float = _f(5.6e-7, 0, INF, doc="wall stretching stiffness, N/m")
    k_beam: float = _f(1.0e-17, 0, INF, doc="wall bending stiffness, N m")
    prestrain: float = _f(0.0, 0, 0.5, hi_open=True,
                          doc="wall springs rest at (1 - prestrain) x their initial length (pre-tension)")
    contraction: float = _f(0.8, 0, 0.95, lo_open=True, doc="peak contraction fraction c")
    pericardium: bool | None = field(default=None, metadata=dict(
        doc="tethered sac around the heart section; null = the mechanism's default"))
    pericardium_gap: float = _f(0.7, 0, 5, lo_open=True, doc="pericardium gap / d")
    k_pericardium: float | None = _f(None, 0, INF, doc="pericardium tether stiffness (null = k_target)")
    elastic_margin: int = _f(4, 2, 1000, doc="points into the rigid tube that keep springs/beams")
    elastic_everywhere: bool = field(default=False, metadata=dict(
        doc="springs/beams round the whole of both walls, not only the heart (measures that skip)"))


@dataclass(frozen=True)
class TimeSpec:
    frequency: float = _f(1.0, 0, 1000, lo_open=True, doc="beat frequency f, Hz")
    periods: float = _f(8.0, 0, 1000, lo_open=True, doc="simulated periods (may be fractional)")
    dt: float | str = field(default="auto", metadata=dict(range=(0, 1, True, False), choices=("auto",),
                                                         doc="time step, s, or 'auto'"))
    dt_safety: float = _f(0.6, 0, 1, lo_open=True, doc="fraction of the measured stable dt used by 'auto'")
    scheme: str = _c("midpoint", ("midpoint", "euler"), doc="time stepper")
    early_stop: float | None = _f(None, 0, 1, lo_open=True,
                                  doc="stop once the change of the per-period mean of u/U still to come "
                                      "(u_drift: geometric series of its last two changes) is below this "
                                      "fraction (null: run all periods)")
    min_periods: int = _f(2, 2, 1000, doc="complete periods before early_stop may act (it needs 3)")


@dataclass(frozen=True)
class OutputSpec:
    samples_per_period: int = _f(40, 1, 100000, doc="output cadence")
    section: str = _c("top", ("top", "left", "right"),
                      doc="rigid cross-section where u/U is measured: top tube middle, or a bend")
    section_points: int = _f(16, 2, 1000, doc="sample points across the section")
    boundary: bool = field(default=True, metadata=dict(doc="write boundary positions"))
    fields: tuple = field(default=(), metadata=dict(
        choices=("vorticity", "pressure", "tracers"), doc="optional fields"))
    snapshots_per_period: int = _f(4, 1, 1000, doc="cadence of optional fields")
    n_tracers: int = _f(2000, 1, 10 ** 7, doc="passive tracers (when 'tracers' is asked)")
    seed: int = _f(0, 0, 2 ** 31, doc="tracer seed")


@dataclass(frozen=True)
class MonitorSpec:
    """Stop criteria that turn numerical failure into a result."""

    every: int = _f(5, 1, 10000, doc="check every N steps")
    cfl_max: float = _f(0.5, 0, INF, lo_open=True, doc="max |u| dt / h")
    move_max: float = _f(0.5, 0, INF, lo_open=True, doc="max boundary move per step / h")
    tether_max: float = _f(0.05, 0, INF, lo_open=True, doc="rigid-wall drift / d that stops the run")
    tether_ok: float = _f(0.01, 0, INF, lo_open=True,
                          doc="rigid-wall drift / d above which a finished run is flagged (attr tether_ok = 0; "
                              "driven walls' lag from their targets likewise: drive_ok = 0)")


@dataclass(frozen=True)
class SolverSpec:
    fft_threads: int = _f(1, 1, 64, doc="FFTW threads of one run (the grid kernels are serial: docs/threads.md)")
    fft_planner: str = _c("shipped", ("shipped", "FFTW_ESTIMATE", "FFTW_MEASURE", "FFTW_PATIENT"),
                          doc="FFTW's plans: shipped = those measured once for the presets' and ladders' grids, kept "
                              "with the package, where FFTW takes them for the run's grid, threads and CPU "
                              "(else ESTIMATE's; the run's attr fft_plans says which). Shipped and ESTIMATE "
                              "plans do not depend on timing, so a run gives the same bits in every process; "
                              "MEASURE and PATIENT time candidate plans and pick differently from process to "
                              "process (docs/planner.md)")
    coupling: str = _c("delta", ("delta", "divergence_free"),
                       doc="fluid-boundary coupling: delta-kernel interpolation and spreading, or the walls "
                           "moved by the curl of an interpolated stream function (continuously "
                           "divergence-free: the lumen keeps its area) with the adjoint spreading; "
                           "docs/coupling.md")
    delta_kernel: str = _c("cosine", ("cosine", "three_point"),
                           doc="the delta coupling's kernel: the SPEC's 4-point cosine one or Roma et al.'s "
                               "3-point one (docs/kernel.md); the divergence-free coupling always uses "
                               "Peskin's 4-point kernel")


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
        from .mechanisms import get_mechanism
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
        """Stable hash of the fully resolved scene (identifies results). Keys
        added after results were first kept leave it unchanged at their
        defaults (``_LATER_KEYS``), so those results keep their identity."""
        d = self.to_dict()
        for (section, key), default in _LATER_KEYS.items():
            if d[section].get(key) == default:
                del d[section][key]
        blob = json.dumps(d, sort_keys=True, default=repr)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def replace(self, **overrides) -> "Scene":
        """A new scene with dotted-key overrides (``replace(**{"fluid.wo": 2})``)."""
        return scene_from_dict(apply_overrides(self.to_dict(), overrides))


# ---------------------------------------------------------------------------
# Building and validation
# ---------------------------------------------------------------------------

def _type_ok(value, annotation) -> tuple[bool, Any]:
    """Check/convert ``value`` against a field annotation (string form)."""
    ann = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    allowed = [a.strip() for a in ann.split("|")]
    if value is None:
        return ("None" in allowed), None
    for a in allowed:
        if a == "bool" and isinstance(value, bool):
            return True, value
        if a == "int" and isinstance(value, int) and not isinstance(value, bool):
            return True, value
        if a == "int" and isinstance(value, float) and value.is_integer():
            return True, int(value)
        if a == "float" and isinstance(value, (int, float)) and not isinstance(value, bool):
            return True, float(value)
        if a == "float" and isinstance(value, str):
            # YAML 1.1 reads 3.24e6 (no exponent sign) as a string.
            try:
                return True, float(value)
            except ValueError:
                pass
        if a == "str" and isinstance(value, str):
            return True, value
        if a == "tuple" and isinstance(value, (list, tuple)):
            return True, tuple(value)
    return False, value


def _range_text(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"{left}{lo:g}, {hi:g}{right}"


def _check_value(path: str, f, value):
    ok, value = _type_ok(value, f.type)
    if not ok:
        raise SceneError(f"{path}: expected {f.type}, got {value!r} ({type(value).__name__})")
    if value is None:
        return value
    choices = f.metadata.get("choices")
    rng = f.metadata.get("range")
    if isinstance(value, tuple):
        bad = [v for v in value if v not in choices]
        if bad:
            raise SceneError(f"{path}: unknown entries {bad}; allowed: {list(choices)}")
        return value
    if isinstance(value, str):
        if choices is not None and value not in choices:
            also = f"a number in {_range_text(*rng)} or " if rng is not None else ""
            raise SceneError(f"{path}: {value!r} is not allowed; give {also}one of {list(choices)}")
        return value
    if rng is not None and not isinstance(value, bool):
        lo, hi, lo_open, hi_open = rng
        bad = (value < lo or value > hi or (lo_open and value == lo) or (hi_open and value == hi)
               or (isinstance(value, float) and not math.isfinite(value)))
        if bad:
            raise SceneError(f"{path}: {value!r} is out of range; allowed {_range_text(*rng)}")
    return value


def build_dataclass(cls, data: dict | None, path: str):
    """Build a frozen dataclass from a mapping, checking keys, types, ranges."""
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise SceneError(f"{path}: expected a mapping, got {data!r}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise SceneError(f"{path}.{unknown[0]}: unknown key; known keys: {sorted(known)}")
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _check_value(f"{path}.{name}", known[name], value)
    return cls(**kwargs)


_SECTIONS = {
    "grid": GridSpec, "fluid": FluidSpec, "structure": StructureSpec, "time": TimeSpec,
    "outputs": OutputSpec, "monitor": MonitorSpec, "solver": SolverSpec,
}


def scene_from_dict(data: dict) -> Scene:
    """Build and validate a :class:`Scene` from a nested mapping."""
    from .mechanisms import get_mechanism, MECHANISMS

    data = copy.deepcopy(data or {})
    if not isinstance(data, dict):
        raise SceneError(f"scene: expected a mapping, got {data!r}")
    data.pop("base", None)
    allowed = set(_SECTIONS) | {"mechanism"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise SceneError(f"{unknown[0]}: unknown section; known sections: {sorted(allowed)}")
    parts = {name: build_dataclass(cls, data.get(name), name) for name, cls in _SECTIONS.items()}
    fluid = data.get("fluid") or {}
    if "mu" in fluid and fluid["mu"] is not None and "wo" not in fluid:
        parts["fluid"] = dataclasses.replace(parts["fluid"], wo=None)
    if (parts["fluid"].mu is None) == (parts["fluid"].wo is None):
        raise SceneError("fluid.mu / fluid.wo: give exactly one of them (the other null)")

    mech = dict(data.get("mechanism") or {})
    name = mech.pop("name", MechanismSpec.name)
    if name not in MECHANISMS:
        raise SceneError(f"mechanism.name: unknown mechanism {name!r}; known: {sorted(MECHANISMS)}")
    params = build_dataclass(get_mechanism(name).Params, mech, "mechanism")
    scene = Scene(mechanism=MechanismSpec(name, params), **parts)
    _check_consistency(scene)
    return scene


def _check_consistency(scene: Scene) -> None:
    """Cross-field rules (geometry must fit and be resolved)."""
    g, s = scene.grid, scene.structure
    hx, hy = g.lx / g.nx, g.ly / g.ny
    if abs(hx - hy) > 1e-9 * hx:
        raise SceneError(f"grid: cells must be square; lx/nx = {hx:.4g} m but ly/ny = {hy:.4g} m")
    h = hx
    cells = s.diameter / h
    if cells < 4:
        raise SceneError(f"grid.nx: {g.nx} gives {cells:.2f} cells across the tube; "
                         f"need >= 4 (nx >= {math.ceil(4 * g.lx / s.diameter)})")
    if s.r_outer <= s.diameter:
        raise SceneError(f"structure.r_outer: {s.r_outer:g} must exceed structure.diameter "
                         f"({s.diameter:g}) so the inner wall has a positive radius")
    half_w = s.length / 2 + s.r_outer + s.wall_offset * h
    half_h = s.r_outer + s.wall_offset * h + (s.pericardium_gap * s.diameter if scene.pericardium else 0.0)
    margin = 3 * h
    if half_w + margin > g.lx / 2:
        raise SceneError(f"grid.lx: {g.lx:g} m is too small for the loop (width {2 * half_w:g} m "
                         f"+ 3 cells each side); allowed >= {2 * (half_w + margin):.4g}")
    if half_h + margin > g.ly / 2:
        raise SceneError(f"grid.ly: {g.ly:g} m is too small for the loop (height {2 * half_h:g} m "
                         f"+ 3 cells each side); allowed >= {2 * (half_h + margin):.4g}")
    from .mechanisms import get_mechanism
    get_mechanism(scene.mechanism.name).validate(scene)


# ---------------------------------------------------------------------------
# YAML and overrides
# ---------------------------------------------------------------------------

def _deep_merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def read_scene_dict(path: str | Path) -> dict:
    """Read a scene YAML file, resolving ``base:`` (relative to the file)."""
    path = Path(path)
    if not path.exists():
        raise SceneError(f"scene file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise SceneError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise SceneError(f"{path}: a scene file must be a mapping of sections")
    base = data.pop("base", None)
    if base is not None:
        data = _deep_merge(read_scene_dict(path.parent / base), data)
    return data


def parse_value(text: str):
    """Parse an override value the way YAML would (``2``, ``1e-4``, ``auto``, ``[a, b]``)."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def apply_overrides(data: dict, overrides: dict) -> dict:
    """Set dotted keys (``"fluid.wo": 2``) in a nested scene mapping."""
    data = copy.deepcopy(data)
    for key, value in overrides.items():
        parts = key.split(".")
        if len(parts) != 2 or not all(parts):
            raise SceneError(f"{key}: overrides are 'section.key=value' (e.g. fluid.wo=2)")
        section, name = parts
        node = data.setdefault(section, {})
        if not isinstance(node, dict):
            raise SceneError(f"{section}: expected a mapping")
        node[name] = value
        if section == "fluid" and name == "wo" and value is not None:
            node["mu"] = None
        if section == "fluid" and name == "mu" and value is not None:
            node["wo"] = None
    return data


def parse_set_options(items: list[str]) -> dict:
    """``["fluid.wo=2", ...]`` -> ``{"fluid.wo": 2, ...}``."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected section.key=value")
        key, text = item.split("=", 1)
        out[key.strip()] = parse_value(text.strip())
    return out


def load_scene(path: str | Path, **overrides) -> Scene:
    """Load a scene YAML file and apply dotted overrides.

    ``load_scene("sweeps/scenes/peristalsis.yaml", **{"fluid.wo": 2})``.
    Keyword names may use ``__`` for the dot: ``load_scene(p, fluid__wo=2)``.
    """
    overrides = {k.replace("__", "."): v for k, v in overrides.items()}
    return scene_from_dict(apply_overrides(read_scene_dict(path), overrides))


def scene_from_yaml(text: str) -> Scene:
    return scene_from_dict(yaml.safe_load(text))
