"""Plan: a sweep file (YAML) expanded into validated jobs.

:func:`load_sweep` reads and checks a sweep file, :func:`expand` turns it
into a list of :class:`Job` (a validated Scene, its coordinates and its
digest). No job is run here (that is :mod:`sweepib.sweep`).

Sweep file (YAML)::

    name: wo                       # optional; default: the file's stem
    scenes:                        # one base scene per label (or `scene: path-or-mapping`)
      mechanism:                   #   the label becomes the coordinate `mechanism`
        peristalsis: scenes/peristalsis.yaml
        impedance: scenes/impedance.yaml
    preset: standard               # resolution level (sweepib/presets/*.yaml); --preset wins
    set: {time.frequency: 1.0}     # fixed overrides for every job
    grid:                          # Cartesian product; coordinate = last part of the key
      fluid.wo: [0.3, 1, 4]
    zip:                           # each group varies together along one coordinate (nx)
      - {grid.nx: [96, 128], grid.ny: [96, 128]}
    exclude:                       # drop combinations (every key of a rule must match)
      - {mechanism: impedance, fluid.wo: 4}

Overrides apply in the order base scene < preset < ``set`` < grid/zip.
Paths are relative to the sweep file.
"""
from __future__ import annotations

import copy
import itertools
import math
import os
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

from .errors import SceneError
from .scene import Scene, apply_overrides, read_scene_dict, scene_from_dict

_TOP_KEYS = ("name", "description", "scene", "scenes", "preset", "set", "grid", "zip", "exclude")
_KEY_RE = re.compile(r"^[a-z_][a-z0-9_]*\.[a-z_][a-z0-9_]*$")


# ---------------------------------------------------------------------------
# The sweep file
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Axis:
    """One dimension of the cube.

    ``keys`` are the dotted scene keys set along it (several for a ``zip``
    group; none for the ``scenes`` axis, whose values are labels).
    ``values[i][j]`` is the value of ``keys[j]`` at position i.
    """

    name: str
    keys: tuple
    values: tuple
    source: str  # "grid", "zip[0]", "scenes"

    @property
    def labels(self) -> list:
        return [v[0] for v in self.values]

    def __len__(self):
        return len(self.values)


@dataclass(frozen=True)
class Sweep:
    """A parsed, structurally validated sweep file (scenes not yet built)."""

    name: str
    source: str                 # file path or "<inline>", used in messages
    root: Path                  # folder that relative paths start from
    text: str                   # the sweep file as YAML (stored in the cube)
    scenes: dict                # label -> path (str) or inline mapping; one entry if no scenes axis
    axes: tuple                 # Axis, in cube order
    set: dict
    exclude: tuple
    preset: str | None
    preset_overrides: dict

    def dims(self) -> list[str]:
        return [a.name for a in self.axes]

    def shape(self) -> tuple:
        return tuple(len(a) for a in self.axes)


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a validated scene at a point of the cube."""

    scene: Scene
    coords: dict   # dim -> value (the first key's value on zip axes)
    index: tuple   # position in the cube
    digest: str    # hash of the fully resolved scene: the job's identity

    def label(self) -> str:
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.coords.items())


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _err(src: str, msg: str) -> SceneError:
    return SceneError(f"{src}: {msg}")


def _check_key(src: str, where: str, key) -> str:
    if not isinstance(key, str) or not _KEY_RE.match(key):
        raise _err(src, f"{where}: {key!r} is not a dotted scene key 'section.key' (e.g. fluid.wo)")
    return key


def _as_list(src: str, where: str, values) -> list:
    if not isinstance(values, list) or not values:
        raise _err(src, f"{where}: expected a non-empty list of values, got {values!r}")
    for v in values:
        if isinstance(v, (dict, list)):
            raise _err(src, f"{where}: values must be scalars, got {v!r}")
    if len({repr(v) for v in values}) != len(values):
        raise _err(src, f"{where}: repeated values in {values!r}")
    return values


def known_presets() -> list[str]:
    folder = resources.files("sweepib") / "presets"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_preset(name: str | None) -> dict:
    """Dotted overrides of a preset: a name under ``sweepib/presets/``, a
    path to a YAML file, or ``None`` / ``"none"`` for no preset."""
    if name is None or name == "none":
        return {}
    if name.endswith((".yaml", ".yml")) or os.sep in name:
        path = Path(name)
        if not path.exists():
            raise SceneError(f"preset {name!r}: file does not exist")
        text = path.read_text()
    else:
        res = resources.files("sweepib") / "presets" / f"{name}.yaml"
        if not res.is_file():
            raise SceneError(f"preset {name!r}: unknown; known presets: {known_presets() + ['none']}")
        text = res.read_text()
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise SceneError(f"preset {name!r}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise SceneError(f"preset {name!r}: expected a mapping of dotted scene keys")
    for key, value in data.items():
        _check_key(f"preset {name!r}", "key", key)
        if isinstance(value, dict):
            raise SceneError(f"preset {name!r}: {key}: expected a scalar, got {value!r}")
    return data


def load_sweep(sweep: str | os.PathLike | dict, preset: str | None = None) -> Sweep:
    """Parse and check a sweep file (or an inline mapping).

    Only the sweep's own structure is checked here; the scenes are built
    (and validated) by :func:`expand`. ``preset`` overrides the file's
    ``preset:`` (``"none"`` for no preset).
    """
    if isinstance(sweep, dict):
        data, src, root, default_name = copy.deepcopy(sweep), "<inline sweep>", Path.cwd(), "sweep"
    else:
        path = Path(sweep)
        if not path.exists():
            raise SceneError(f"sweep file {str(path)!r} does not exist")
        src, root, default_name = str(path), path.resolve().parent, path.stem
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise SceneError(f"{src}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise _err(src, "a sweep file must be a mapping")
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise _err(src, f"{unknown[0]}: unknown sweep entry; known: {list(_TOP_KEYS)}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not re.match(r"^[A-Za-z0-9_.-]+$", name):
        raise _err(src, f"name: {name!r} must be a plain file name (letters, digits, _ . -)")

    # base scene(s)
    if ("scene" in data) == ("scenes" in data):
        raise _err(src, "give exactly one of 'scene' (one base scene) and 'scenes' (a labelled axis of them)")
    axes = []
    if "scene" in data:
        scene = data["scene"]
        if not isinstance(scene, (str, dict)):
            raise _err(src, f"scene: expected a path or a mapping, got {scene!r}")
        scenes = {None: scene}
    else:
        block = data["scenes"]
        if not isinstance(block, dict) or len(block) != 1:
            raise _err(src, "scenes: expected one axis name mapping labels to scenes, "
                            "e.g. {mechanism: {peristalsis: scenes/peristalsis.yaml}}")
        (axis_name, labelled), = block.items()
        if not isinstance(labelled, dict) or not labelled:
            raise _err(src, f"scenes.{axis_name}: expected a mapping label -> scene path or mapping")
        for label, scene in labelled.items():
            if not isinstance(scene, (str, dict)):
                raise _err(src, f"scenes.{axis_name}.{label}: expected a path or a mapping, got {scene!r}")
        scenes = {str(k): v for k, v in labelled.items()}
        axes.append(Axis(str(axis_name), (), tuple((k,) for k in scenes), "scenes"))

    # fixed overrides
    fixed = data.get("set") or {}
    if not isinstance(fixed, dict):
        raise _err(src, f"set: expected a mapping of dotted scene keys, got {fixed!r}")
    for key, value in fixed.items():
        _check_key(src, "set", key)
        if isinstance(value, dict):
            raise _err(src, f"set.{key}: expected a scalar or list, got {value!r}")
    seen = {k: f"set.{k}" for k in fixed}

    def claim(key, where):
        if key in seen:
            raise _err(src, f"{where}: {key} is already set by {seen[key]}")
        seen[key] = where

    grid = data.get("grid") or {}
    if not isinstance(grid, dict):
        raise _err(src, f"grid: expected a mapping of dotted scene keys to value lists, got {grid!r}")
    for key, values in grid.items():
        _check_key(src, "grid", key)
        claim(key, f"grid.{key}")
        values = _as_list(src, f"grid.{key}", values)
        axes.append(Axis(key.split(".")[1], (key,), tuple((v,) for v in values), "grid"))

    groups = data.get("zip") or []
    if not isinstance(groups, list):
        raise _err(src, f"zip: expected a list of mappings, got {groups!r}")
    for i, group in enumerate(groups):
        where = f"zip[{i}]"
        if not isinstance(group, dict) or not group:
            raise _err(src, f"{where}: expected a mapping of dotted keys to equally long lists")
        lists = []
        for key, values in group.items():
            _check_key(src, where, key)
            claim(key, f"{where}.{key}")
            lists.append(_as_list(src, f"{where}.{key}", values))
        lengths = {len(v) for v in lists}
        if len(lengths) != 1:
            raise _err(src, f"{where}: lists have different lengths "
                            f"{dict(zip(group, (len(v) for v in lists)))}")
        keys = tuple(group)
        axes.append(Axis(keys[0].split(".")[1], keys, tuple(zip(*lists)), where))

    names = [a.name for a in axes]
    for a in axes:
        if names.count(a.name) > 1:
            clash = [b.source + (f".{b.keys[0]}" if b.keys else "") for b in axes if b.name == a.name]
            raise _err(src, f"coordinate name {a.name!r} is used by {clash}; "
                            "sweep two keys with the same last part in separate sweeps")

    # exclusion rules: keys are coordinate names or dotted keys of an axis
    rules = data.get("exclude") or []
    if not isinstance(rules, list):
        raise _err(src, f"exclude: expected a list of mappings, got {rules!r}")
    key_to_dim = {k: a.name for a in axes for k in a.keys}
    for a in axes:
        key_to_dim[a.name] = a.name
    norm = []
    for i, rule in enumerate(rules):
        if not isinstance(rule, dict) or not rule:
            raise _err(src, f"exclude[{i}]: expected a mapping coordinate -> value(s)")
        r = {}
        for key, values in rule.items():
            if key not in key_to_dim:
                raise _err(src, f"exclude[{i}].{key}: not a swept coordinate; known: {sorted(key_to_dim)}")
            r[key] = values if isinstance(values, list) else [values]
        norm.append(r)

    preset_name = data.get("preset") if preset is None else preset
    if preset_name is not None and not isinstance(preset_name, str):
        raise _err(src, f"preset: expected a name, got {preset_name!r}")
    overrides = load_preset(preset_name)
    text = yaml.safe_dump(data, sort_keys=False)
    return Sweep(name=name, source=src, root=root, text=text, scenes=scenes, axes=tuple(axes),
                 set=dict(fixed), exclude=tuple(norm),
                 preset=None if preset_name in (None, "none") else preset_name,
                 preset_overrides=overrides)


# ---------------------------------------------------------------------------
# Expansion
# ---------------------------------------------------------------------------

def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def _scene_dict(sweep: Sweep, label, spec) -> dict:
    where = "scene" if label is None else f"scenes.{sweep.axes[0].name}.{label}"
    try:
        if isinstance(spec, str):
            return read_scene_dict(sweep.root / spec)
        spec = copy.deepcopy(spec)
        base = spec.pop("base", None)
        return _merge(read_scene_dict(sweep.root / base), spec) if base else spec
    except SceneError as exc:
        raise _err(sweep.source, f"{where}: {exc}") from None


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return a == b


def _matches(rule: dict, point: dict) -> bool:
    """``point`` maps coordinate names and dotted keys to one job's values."""
    return all(any(_same(point[k], v) for v in vals) for k, vals in rule.items())


def _points(sweep: Sweep):
    """Every point of the cube: (index, coords, point, overrides by source)."""
    for index in itertools.product(*(range(len(a)) for a in sweep.axes)):
        coords, point, over = {}, {}, {}
        for axis, i in zip(sweep.axes, index):
            vals = axis.values[i]
            coords[axis.name] = vals[0]
            point[axis.name] = vals[0]
            for key, v in zip(axis.keys, vals):
                point[key] = v
                over[key] = (v, f"{axis.source}.{key}")
        yield index, coords, point, over


def expand(sweep: Sweep | str | os.PathLike | dict, preset: str | None = None) -> list[Job]:
    """Build and validate every job of a sweep.

    Raises :class:`SceneError` naming the sweep entry if any job's scene is
    invalid, before anything runs. Excluded points are left out.
    Each job runs single-threaded (``solver.fft_threads = 1``) unless the
    sweep sets ``solver.fft_threads`` itself.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    bases = {label: _scene_dict(sweep, label, spec) for label, spec in sweep.scenes.items()}
    scene_axis = sweep.axes[0].name if sweep.axes and sweep.axes[0].source == "scenes" else None
    forced = {} if "solver.fft_threads" in sweep.set or any(
        "solver.fft_threads" in a.keys for a in sweep.axes) else {"solver.fft_threads": 1}
    jobs = []
    for index, coords, point, over in _points(sweep):
        if any(_matches(rule, point) for rule in sweep.exclude):
            continue
        label = coords[scene_axis] if scene_axis else None
        layers = [sweep.preset_overrides, sweep.set, {k: v for k, (v, _) in over.items()}, forced]
        where = {k: f"preset {sweep.preset}: {k}" for k in sweep.preset_overrides}
        where.update({k: f"set.{k}" for k in sweep.set})
        where.update({k: w for k, (_, w) in over.items()})
        data = bases[label]
        try:
            for layer in layers:
                data = apply_overrides(data, layer)
            scene = scene_from_dict(data)
        except SceneError as exc:
            msg = str(exc)
            key = msg.split(":", 1)[0].strip()
            entry = where.get(key) or ", ".join(w for k, w in where.items() if k.split(".")[0] == key)
            if not entry:
                entry = "scene" if label is None else f"scenes.{scene_axis}.{label}"
            job = ", ".join(f"{k}={_fmt(v)}" for k, v in coords.items())
            raise _err(sweep.source, f"{entry} (job {job or 'the only one'}): {msg}") from None
        jobs.append(Job(scene=scene, coords=coords, index=index, digest=scene.digest()))
    if sweep.exclude and len(jobs) == 0:
        raise _err(sweep.source, "exclude: every job is excluded")
    for i, rule in enumerate(sweep.exclude):
        if not any(_matches(rule, p) for _, _, p, _ in _points(sweep)):
            raise _err(sweep.source, f"exclude[{i}]: {rule} matches no job (a typo in a value?)")
    return jobs
