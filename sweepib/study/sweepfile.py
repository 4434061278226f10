"""The sweep file: YAML read and checked into a :class:`Sweep` (its axes, fixed
overrides, exclusions and preset); :func:`~sweepib.study.planner.expand` turns
it into :class:`Job` s. Nothing is run here (that is
:mod:`sweepib.study.executors`).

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
Relative paths (``scene:``, ``scenes:``, a ``base:`` inside an inline scene)
start from the sweep file's folder, not from where the command runs.

``name`` names the sweep's folder ``<results>/<name>/`` (its job files,
logs, plan) and its cube ``<results>/<name>.nc``: two sweep files with the
same name share both, and a gather refuses to drop cells another file's
sweep made (``force`` to do it anyway).
"""
from __future__ import annotations

import copy
import os
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..errors import SceneError
from ..scene import Scene
from ..scene.fields import show, show_key
from ..scene.load import check_dotted_key, read_yaml_file
from ..scene.presets import Convergence, convergence, load_preset

_TOP_KEYS = ("name", "description", "scene", "scenes", "preset", "set", "grid", "zip", "exclude")



@dataclass(frozen=True)
class Axis:
    """One dimension of the cube.

    ``keys`` are the dotted scene keys set along it (several for a ``zip``
    group; none for the ``scenes`` axis, whose values are labels).
    ``values[i][j]`` is the value of ``keys[j]`` at position i; on a
    ``relative`` axis it is a perturbation: the job's value is the scene's
    times 1 + it (a preset's ``converge.members``).
    """

    name: str
    keys: tuple
    values: tuple
    source: str  # "grid", "zip[0]", "scenes", "preset <name>: converge.levels"
    relative: bool = False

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
    convergence: Convergence | None = None   # the preset's converge: (level, member axes)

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
        return ", ".join(f"{k}={format_value(v)}" for k, v in self.coords.items())


def format_value(v) -> str:
    """A coordinate value as labels and logs show it (floats in %g)."""
    return f"{v:g}" if isinstance(v, float) else str(v)


def sweep_error(src: str, msg: str) -> SceneError:
    """A SceneError whose message starts with the sweep file it is about."""
    return SceneError(f"{src}: {msg}")


def _as_list(src: str, where: str, values) -> list:
    if not isinstance(values, list) or not values:
        raise sweep_error(src, f"{where}: expected a non-empty list of values, got {show(values)}")
    for v in values:
        if isinstance(v, (dict, list)):
            raise sweep_error(src, f"{where}: values must be scalars, got {show(v)}")
    if len({repr(v) for v in values}) != len(values):
        raise sweep_error(src, f"{where}: repeated values in {show(values)}")
    return values


def load_sweep(sweep: str | os.PathLike | dict, preset: str | None = None) -> Sweep:
    """Parse and check a sweep file (or an inline mapping).

    Only the sweep's own structure is checked here; the scenes are built
    (and validated) by :func:`expand`. ``preset`` overrides the file's
    ``preset:`` (``"none"`` for no preset).
    """
    data, src, root, default_name = _read(sweep)
    unknown = sorted(set(data) - set(_TOP_KEYS), key=str)
    if unknown:
        raise sweep_error(src, f"{show_key(unknown[0])}: unknown sweep entry; known: {list(_TOP_KEYS)}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not re.match(r"^[A-Za-z0-9_.-]+$", name):
        raise sweep_error(src, f"name: {show(name)} must be a plain file name (letters, digits, _ . -)")
    scenes, axes = _scenes(src, data)
    fixed = _fixed(src, data.get("set"))
    seen = {k: f"set.{k}" for k in fixed}
    axes += _grid_axes(src, data.get("grid"), seen) + _zip_axes(src, data.get("zip"), seen)
    preset_name = data.get("preset") if preset is None else preset
    if preset_name is not None and not isinstance(preset_name, str):
        raise sweep_error(src, f"preset: expected a name, got {show(preset_name)}")
    conv = convergence(preset_name)
    axes += _convergence_axes(src, conv, seen)
    names = [a.name for a in axes]
    for a in axes:
        if names.count(a.name) > 1:
            clash = [b.source + (f".{b.keys[0]}" if b.keys else "") for b in axes if b.name == a.name]
            raise sweep_error(src, f"coordinate name {a.name!r} is used by {clash}; "
                            "sweep two keys with the same last part in separate sweeps")
    norm = _exclusions(src, data.get("exclude"), axes)
    overrides = load_preset(preset_name)
    text = yaml.safe_dump(data, sort_keys=False)
    return Sweep(name=name, source=src, root=root, text=text, scenes=scenes, axes=tuple(axes),
                 set=dict(fixed), exclude=tuple(norm),
                 preset=None if preset_name in (None, "none") else preset_name,
                 preset_overrides=overrides, convergence=conv)


def _read(sweep) -> tuple:
    """(data, source for messages, root of relative paths, default name)."""
    if isinstance(sweep, dict):
        data, src, root, default_name = copy.deepcopy(sweep), "<inline sweep>", Path.cwd(), "sweep"
    else:
        path = Path(sweep)
        data = read_yaml_file(path, "sweep file")
        src, root, default_name = str(path), path.resolve().parent, path.stem
    if not isinstance(data, dict):
        raise sweep_error(src, "a sweep file must be a mapping" + (" (the file is empty)" if data is None else ""))
    return data, src, root, default_name


def _scene_spec(src: str, where: str, scene):
    if not isinstance(scene, (str, dict)) or not scene:
        raise sweep_error(src, f"{where}: expected a path or a mapping, got {show(scene)}")
    return scene


def _scenes(src: str, data: dict) -> tuple[dict, list]:
    """The base scene(s): label -> path or mapping, and the scenes axis if any."""
    if ("scene" in data) == ("scenes" in data):
        raise sweep_error(src, "give exactly one of 'scene' (one base scene) and 'scenes' (a labelled axis of them)")
    if "scene" in data:
        return {None: _scene_spec(src, "scene", data["scene"])}, []
    block = data["scenes"]
    if not isinstance(block, dict) or len(block) != 1:
        raise sweep_error(src, "scenes: expected one axis name mapping labels to scenes, "
                        "e.g. {mechanism: {peristalsis: scenes/peristalsis.yaml}}")
    (axis_name, labelled), = block.items()
    if not isinstance(axis_name, str) or not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", axis_name):
        raise sweep_error(src, f"scenes: {show_key(axis_name)} is not a coordinate name (letters, digits, _)")
    if not isinstance(labelled, dict) or not labelled:
        raise sweep_error(src, f"scenes.{axis_name}: expected a mapping label -> scene path or mapping")
    for label, scene in labelled.items():
        _scene_spec(src, f"scenes.{axis_name}.{show_key(label)}", scene)
    if len({str(k) for k in labelled}) != len(labelled):
        raise sweep_error(src, f"scenes.{axis_name}: labels {list(labelled)} repeat as text")
    scenes = {str(k): v for k, v in labelled.items()}
    return scenes, [Axis(axis_name, (), tuple((k,) for k in scenes), "scenes")]


def _fixed(src: str, fixed) -> dict:
    fixed = fixed or {}
    if not isinstance(fixed, dict):
        raise sweep_error(src, f"set: expected a mapping of dotted scene keys, got {show(fixed)}")
    for key, value in fixed.items():
        check_dotted_key(src, "set", key)
        if isinstance(value, dict):
            raise sweep_error(src, f"set.{key}: expected a scalar or list, got {show(value)}")
    return fixed


def _claim(src: str, seen: dict, key: str, where: str) -> None:
    if key in seen:
        raise sweep_error(src, f"{where}: {key} is already set by {seen[key]}")
    seen[key] = where


def _grid_axes(src: str, grid, seen: dict) -> list:
    grid = grid or {}
    if not isinstance(grid, dict):
        raise sweep_error(src, f"grid: expected a mapping of dotted scene keys to value lists, got {show(grid)}")
    axes = []
    for key, values in grid.items():
        check_dotted_key(src, "grid", key)
        _claim(src, seen, key, f"grid.{key}")
        values = _as_list(src, f"grid.{key}", values)
        axes.append(Axis(key.split(".")[1], (key,), tuple((v,) for v in values), "grid"))
    return axes


def _zip_axes(src: str, groups, seen: dict) -> list:
    groups = groups or []
    if not isinstance(groups, list):
        raise sweep_error(src, f"zip: expected a list of mappings, got {show(groups)}")
    axes = []
    for i, group in enumerate(groups):
        where = f"zip[{i}]"
        if not isinstance(group, dict) or not group:
            raise sweep_error(src, f"{where}: expected a mapping of dotted keys to equally long lists")
        lists = []
        for key, values in group.items():
            check_dotted_key(src, where, key)
            _claim(src, seen, key, f"{where}.{key}")
            lists.append(_as_list(src, f"{where}.{key}", values))
        lengths = {len(v) for v in lists}
        if len(lengths) != 1:
            raise sweep_error(src, f"{where}: lists have different lengths "
                            f"{dict(zip(group, (len(v) for v in lists)))}")
        keys = tuple(group)
        axes.append(Axis(keys[0].split(".")[1], keys, tuple(zip(*lists)), where))
    return axes


def _convergence_axes(src: str, conv: Convergence | None, seen: dict) -> list:
    """The ``level`` axis (and ``member`` axis) a preset's ``converge:`` adds."""
    if conv is None:
        return []
    where = f"preset {conv.preset}: converge"
    for key in (*conv.levels, conv.member_key):
        if key and key in seen:
            raise sweep_error(src, f"{seen[key]}: {key} is also set by {where} (the preset's grid ladder and "
                                   "members); leave it to the preset, or use another preset")
    axes = [Axis("level", tuple(conv.levels), tuple(zip(*conv.levels.values())), f"{where}.levels")]
    if conv.member_key:
        axes.append(Axis("member", (conv.member_key,), tuple((e,) for e in conv.members),
                         f"{where}.members", relative=True))
    return axes


def _exclusions(src: str, rules, axes) -> list:
    """Exclusion rules: keys are coordinate names or dotted keys of an axis."""
    rules = rules or []
    if not isinstance(rules, list):
        raise sweep_error(src, f"exclude: expected a list of mappings, got {show(rules)}")
    key_to_dim = {k: a.name for a in axes for k in a.keys}
    for a in axes:
        key_to_dim[a.name] = a.name
    norm = []
    for i, rule in enumerate(rules):
        if not isinstance(rule, dict) or not rule:
            raise sweep_error(src, f"exclude[{i}]: expected a mapping coordinate -> value(s)")
        r = {}
        for key, values in rule.items():
            if not isinstance(key, str) or key not in key_to_dim:
                raise sweep_error(src, f"exclude[{i}].{show_key(key)}: not a swept coordinate; "
                                       f"known: {sorted(key_to_dim)}")
            values = values if isinstance(values, list) else [values]
            if any(isinstance(v, (dict, list)) for v in values):
                raise sweep_error(src, f"exclude[{i}].{key}: values must be scalars, got {show(values)}")
            r[key] = values
        norm.append(r)
    return norm
