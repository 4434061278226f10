"""Building scenes: from nested mappings (validated field by field, then the
cross-field rules), from YAML files with ``base:`` chains, and from dotted
overrides such as ``fluid.wo=2``."""
from __future__ import annotations

import copy
import dataclasses
import math
import re
from pathlib import Path

import yaml

from ..errors import SceneError
from .fields import build_dataclass, show, show_key
from .schema import (FluidSpec, GridSpec, MechanismSpec, MonitorSpec, OutputSpec, Scene, SolverSpec,
                     StructureSpec, TimeSpec)

_SECTIONS = {
    "grid": GridSpec, "fluid": FluidSpec, "structure": StructureSpec, "time": TimeSpec,
    "outputs": OutputSpec, "monitor": MonitorSpec, "solver": SolverSpec,
}


def field_classes() -> list[tuple[str, str | None, type]]:
    """``(section, mechanism or None, dataclass)`` of every section's fields:
    the fixed sections, then each registered mechanism's parameters (section
    ``mechanism``, by name)."""
    from ..mechanisms import MECHANISMS

    return [(name, None, cls) for name, cls in _SECTIONS.items()] + [
        ("mechanism", name, MECHANISMS[name].Params) for name in sorted(MECHANISMS)
        if MECHANISMS[name].Params is not None]


def scene_from_dict(data: dict) -> Scene:
    """Build and validate a :class:`Scene` from a nested mapping."""
    from ..mechanisms import get_mechanism, MECHANISMS

    data = copy.deepcopy(data or {})
    if not isinstance(data, dict):
        raise SceneError(f"scene: expected a mapping, got {show(data)}")
    data.pop("base", None)
    allowed = set(_SECTIONS) | {"mechanism"}
    unknown = sorted(set(data) - allowed, key=str)
    if unknown:
        raise SceneError(f"{show_key(unknown[0])}: unknown section; known sections: {sorted(allowed)}")
    parts = {name: build_dataclass(cls, data.get(name), name) for name, cls in _SECTIONS.items()}
    fluid = data.get("fluid") or {}
    if "mu" in fluid and fluid["mu"] is not None and "wo" not in fluid:
        parts["fluid"] = dataclasses.replace(parts["fluid"], wo=None)
    if (parts["fluid"].mu is None) == (parts["fluid"].wo is None):
        raise SceneError("fluid.mu / fluid.wo: give exactly one of them (the other null)")

    mech = data.get("mechanism") or {}
    if not isinstance(mech, dict):
        raise SceneError(f"mechanism: expected a mapping, got {show(mech)}")
    mech = dict(mech)
    name = mech.pop("name", MechanismSpec.name)
    if not isinstance(name, str) or name not in MECHANISMS:
        raise SceneError(f"mechanism.name: unknown mechanism {show(name)}; known: {sorted(MECHANISMS)}")
    cls = get_mechanism(name)
    params = build_dataclass(cls.Params, mech, "mechanism", cls.effective_ranges(mech))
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
    from ..mechanisms import get_mechanism
    get_mechanism(scene.mechanism.name).validate(scene)


def deep_merge(base: dict, top: dict) -> dict:
    """``top`` merged into a copy of ``base``, mapping by mapping."""
    out = copy.deepcopy(base)
    for k, v in top.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def read_yaml_file(path: str | Path, what: str):
    """The YAML document in the file ``path`` (None if it is empty); a
    SceneError naming the file and ``what`` it should be if it is missing, a
    folder, not UTF-8 text or not YAML."""
    path = Path(path)
    if not path.exists():
        raise SceneError(f"{what} {str(path)!r} does not exist")
    if path.is_dir():
        raise SceneError(f"{path}: is a folder; expected a {what} (YAML)")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not UTF-8 text (byte {exc.start}); expected a {what} (YAML)") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SceneError(f"{path}: not valid YAML ({exc})") from None
    except (ValueError, OverflowError, RecursionError) as exc:   # e.g. a date YAML reads but Python cannot hold
        raise SceneError(f"{path}: YAML that cannot be read ({exc})") from None


def _read_chain(path: Path, seen: tuple = ()) -> dict:
    if path.resolve() in seen:
        raise SceneError(f"{path}: base: the chain of base files comes back to this file")
    data = read_yaml_file(path, "scene file")
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise SceneError(f"{path}: a scene file must be a mapping of sections, got {type(data).__name__}")
    base = data.pop("base", None)
    if base is not None:
        if not isinstance(base, str) or not base:
            raise SceneError(f"{path}: base: expected the path of a scene file, got {base!r}")
        target = path.parent / base
        if not target.exists():
            raise SceneError(f"{path}: base: {base!r} not found (looked for {target.resolve()}; a relative "
                             "base: starts from the folder of the file that names it)")
        data = deep_merge(_read_chain(target, seen + (path.resolve(),)), data)
    return data


_NEEDS = ("a scene must name `base:` (a scene file it builds on) or a `mechanism:` "
          "(e.g. mechanism: {name: peristalsis})")


def read_scene_dict(path: str | Path) -> dict:
    """Read a scene YAML file, resolving ``base:`` (relative to the file).

    The file must name a ``base:`` scene or a ``mechanism:`` (an empty file
    is refused rather than run as the built-in defaults); the base files it
    names need not."""
    path = Path(path)
    raw = read_yaml_file(path, "scene file")
    if raw is None or raw == {}:
        raise SceneError(f"{path}: the file is empty; {_NEEDS}")
    if isinstance(raw, dict) and not ({"base", "mechanism"} & set(raw)):
        raise SceneError(f"{path}: names neither `base:` nor `mechanism:`; {_NEEDS}")
    return _read_chain(path)


def parse_value(text: str):
    """Parse an override value the way YAML would (``2``, ``1e-4``, ``auto``, ``[a, b]``)."""
    try:
        return yaml.safe_load(text)
    except (yaml.YAMLError, ValueError, OverflowError):   # (a date YAML reads, Python cannot hold)
        return text


def apply_overrides(data: dict, overrides: dict) -> dict:
    """Set dotted keys (``"fluid.wo": 2``) in a nested scene mapping."""
    data = copy.deepcopy(data)
    for key, value in overrides.items():
        parts = key.split(".")
        if len(parts) != 2 or not all(parts):
            raise SceneError(f"{show_key(key)}: overrides are 'section.key=value' (e.g. fluid.wo=2)")
        section, name = parts
        node = data.get(section)
        if node is None:   # (an empty section in YAML reads as null)
            node = data[section] = {}
        if not isinstance(node, dict):
            raise SceneError(f"{section}: expected a mapping, got {show(node)}")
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
            raise SceneError(f"override {item!r}: expected section.key=value (e.g. fluid.wo=2)")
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


_KEY_RE = re.compile(r"^[a-z_][a-z0-9_]*\.[a-z_][a-z0-9_]*$")


def check_dotted_key(src: str, where: str, key) -> str:
    """``key`` if it is a dotted scene key ``section.key``; else a SceneError naming ``src`` and ``where``."""
    if not isinstance(key, str) or not _KEY_RE.match(key):
        raise SceneError(f"{src}: {where}: {show(key, 40)} is not a dotted scene key 'section.key' (e.g. fluid.wo)")
    return key
