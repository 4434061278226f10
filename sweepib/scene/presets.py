"""Presets: resolution levels kept as data (``sweepib/presets/*.yaml``), each a
mapping of dotted scene keys applied on top of a base scene, plus two
reserved keys that are not scene keys: ``error_budget:``, the preset's
measured u_mean error per mechanism and Wo (:func:`error_table`), and
``converge:``, the grid ladder and perturbed members each cell of a sweep is
expanded into (:func:`convergence`)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import yaml

from ..errors import SceneError
from .load import check_dotted_key

#: Top-level preset keys that are data about the preset, not scene keys.
RESERVED_KEYS = ("error_budget", "converge")
#: The error kinds of an ``error_budget``: relative to the reference's u_mean,
#: or in units of U (where the flow is near zero and a ratio means nothing).
ERROR_KINDS = ("relative", "absolute")
_BUDGET_KEYS = ("quantity", "source", "frequency", "notes") + ERROR_KINDS


def known_presets() -> list[str]:
    folder = resources.files("sweepib") / "presets"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def _read_preset(name: str) -> dict:
    """The preset file's mapping (a name under ``sweepib/presets/`` or a YAML path)."""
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
    return data


def load_preset(name: str | None) -> dict:
    """Dotted overrides of a preset: a name under ``sweepib/presets/``, a
    path to a YAML file, or ``None`` / ``"none"`` for no preset. The
    reserved keys (:data:`RESERVED_KEYS`) are left out."""
    if name is None or name == "none":
        return {}
    data = {k: v for k, v in _read_preset(name).items() if k not in RESERVED_KEYS}
    for key, value in data.items():
        check_dotted_key(f"preset {name!r}", "key", key)
        if isinstance(value, dict):
            raise SceneError(f"preset {name!r}: {key}: expected a scalar, got {value!r}")
    return data


@dataclass(frozen=True)
class ErrorTable:
    """A preset's measured u_mean error, as its ``error_budget:`` states it.

    Attributes
    ----------
    preset : str
    quantity : str
        What the errors are of (``u_mean``).
    source : str
        Where the numbers come from (a page, a ladder); '' when the preset
        states none.
    frequency : float, Hz
        The heart rate the cells were measured at; a cell at another rate
        has no table value.
    relative : dict (mechanism, wo) -> float
        (u_preset - u_reference) / u_reference, signed (0.05 = +5 %).
    absolute : dict (mechanism, wo) -> float, units of U
        u_preset - u_reference, where the flow is near zero.
    notes : dict mechanism -> str
        What the numbers do not say (cells without a claim, ranges).
    """

    preset: str
    quantity: str = "u_mean"
    source: str = ""
    frequency: float = 1.0
    relative: dict = field(default_factory=dict)
    absolute: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)

    @property
    def measured(self) -> bool:
        """True when the table holds at least one number."""
        return bool(self.relative or self.absolute)

    def error(self, mechanism: str, wo: float, frequency: float | None = None) -> tuple[str, float] | None:
        """``(kind, value)`` of the cell at ``wo`` (within 1e-9 relative) and,
        if given, ``frequency`` (the table's), or None."""
        if frequency is not None and not math.isclose(frequency, self.frequency, rel_tol=1e-9):
            return None
        for kind in ERROR_KINDS:
            for (m, w), value in getattr(self, kind).items():
                if m == mechanism and math.isclose(w, float(wo), rel_tol=1e-9):
                    return kind, value
        return None


def _number(src: str, where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError(f"{src}: {where}: expected a finite number, got {value!r}")
    return float(value)


def _cells(src: str, kind: str, data) -> dict:
    if not isinstance(data, dict):
        raise SceneError(f"{src}: error_budget.{kind}: expected a mapping mechanism -> {{wo: error}}, "
                         f"got {data!r}")
    from ..mechanisms import MECHANISMS
    cells = {}
    for mech, per_wo in data.items():
        if mech not in MECHANISMS:
            raise SceneError(f"{src}: error_budget.{kind}.{mech}: unknown mechanism; known: {sorted(MECHANISMS)}")
        if not isinstance(per_wo, dict):
            raise SceneError(f"{src}: error_budget.{kind}.{mech}: expected a mapping wo -> error, got {per_wo!r}")
        for wo, err in per_wo.items():
            w = _number(src, f"error_budget.{kind}.{mech}: Wo", wo)
            if not w > 0:
                raise SceneError(f"{src}: error_budget.{kind}.{mech}: Wo {wo!r} must be > 0")
            cells[(mech, w)] = _number(src, f"error_budget.{kind}.{mech}.{wo}", err)
    return cells


def error_table(name: str | None) -> ErrorTable:
    """The measured u_mean error of a preset, read from its ``error_budget:``.

    A preset without the key (or ``None`` / ``"none"``) has an empty table
    (``measured`` False). A key of the wrong shape raises SceneError naming
    the preset and the key.
    """
    if name is None or name == "none":
        return ErrorTable(preset="none")
    src = f"preset {name!r}"
    budget = _read_preset(name).get("error_budget")
    if budget is None:
        return ErrorTable(preset=name)
    if not isinstance(budget, dict):
        raise SceneError(f"{src}: error_budget: expected a mapping, got {budget!r}")
    unknown = sorted(set(budget) - set(_BUDGET_KEYS))
    if unknown:
        raise SceneError(f"{src}: error_budget.{unknown[0]}: unknown key; known: {list(_BUDGET_KEYS)}")
    text = {}
    for key in ("quantity", "source"):
        if not isinstance(budget.get(key, ""), str):
            raise SceneError(f"{src}: error_budget.{key}: expected text, got {budget[key]!r}")
        text[key] = budget.get(key, "")
    if text["quantity"] not in ("", "u_mean"):
        raise SceneError(f"{src}: error_budget.quantity: {text['quantity']!r}; only u_mean is measured")
    notes = budget.get("notes") or {}
    if not isinstance(notes, dict) or not all(isinstance(v, str) for v in notes.values()):
        raise SceneError(f"{src}: error_budget.notes: expected a mapping mechanism -> text, got {notes!r}")
    frequency = _number(src, "error_budget.frequency", budget.get("frequency", 1.0))
    if not frequency > 0:
        raise SceneError(f"{src}: error_budget.frequency: {frequency!r} must be > 0 (Hz)")
    cells = {kind: _cells(src, kind, budget.get(kind) or {}) for kind in ERROR_KINDS}
    both = sorted(set(cells["relative"]) & set(cells["absolute"]))
    if both:
        raise SceneError(f"{src}: error_budget: {both[0][0]} at Wo {both[0][1]:g} is both relative and absolute")
    return ErrorTable(preset=name, quantity="u_mean", source=text["source"], frequency=frequency,
                      notes=dict(notes), **cells)


@dataclass(frozen=True)
class Convergence:
    """A preset's ``converge:``: what each cell of a sweep expands into.

    Attributes
    ----------
    preset : str
    levels : dict dotted key -> tuple
        The grid ladder, coarsest first: the keys vary together along the
        cube's ``level`` dimension (e.g. ``grid.nx`` and ``grid.ny``).
    order : float
        The measured order of convergence used where only two levels finished.
    member_key : str
        The scene key the members perturb ('' for no members).
    members : tuple of float
        Relative perturbations of ``member_key``'s value (value times 1 + eps),
        along the cube's ``member`` dimension; the first is 0 (the cell's own run).
    member_mechanisms : tuple of str
        The mechanisms whose cells get members (the others run eps = 0 only).
        Members run on the coarsest level only.
    members_first, members_add : int, and members_tolerance : float
        Adaptive members (``first``, ``add``, ``tolerance`` in the YAML): a
        cell runs ``members_first`` of them, then ``members_add`` more at a
        time while their prediction half-width exceeds ``members_tolerance``
        x max(|u_mean|, 0.1 U), up to all of ``members``
        (:func:`sweepib.analysis.uncertainty.members_needed`); 0: all at once.
    source : str
        Where the choices are measured.
    notes : dict mechanism -> str
        What a band of that mechanism does not say (e.g. a ladder without a
        grid limit), added to each of its cells' ``u_mean_error_method``.
    """

    preset: str
    levels: dict
    order: float
    member_key: str = ""
    members: tuple = (0.0,)
    member_mechanisms: tuple = ()
    members_first: int = 0
    members_add: int = 2
    members_tolerance: float = 0.0
    source: str = ""
    notes: dict = field(default_factory=dict)


_CONVERGE_KEYS = ("levels", "order", "members", "source", "notes")
_MEMBER_KEYS = ("key", "relative", "mechanisms", "first", "add", "tolerance")


def convergence(name: str | None) -> Convergence | None:
    """The ``converge:`` of a preset, or None if it has none. A key of the
    wrong shape raises SceneError naming the preset and the key."""
    if name is None or name == "none":
        return None
    src = f"preset {name!r}"
    spec = _read_preset(name).get("converge")
    if spec is None:
        return None
    if not isinstance(spec, dict):
        raise SceneError(f"{src}: converge: expected a mapping, got {spec!r}")
    unknown = sorted(set(spec) - set(_CONVERGE_KEYS))
    if unknown:
        raise SceneError(f"{src}: converge.{unknown[0]}: unknown key; known: {list(_CONVERGE_KEYS)}")
    levels = spec.get("levels")
    if not isinstance(levels, dict) or not levels:
        raise SceneError(f"{src}: converge.levels: expected a mapping of dotted keys to equally long lists")
    for key, values in levels.items():
        check_dotted_key(src, "converge.levels", key)
        if not isinstance(values, list) or len(values) < 2:
            raise SceneError(f"{src}: converge.levels.{key}: expected a list of at least 2 values, got {values!r}")
    if len({len(v) for v in levels.values()}) != 1:
        raise SceneError(f"{src}: converge.levels: lists have different lengths "
                         f"{ {k: len(v) for k, v in levels.items()} }")
    order = _number(src, "converge.order", spec.get("order"))
    if not order > 0:
        raise SceneError(f"{src}: converge.order: {order!r} must be > 0")
    members = spec.get("members") or {}
    if not isinstance(members, dict):
        raise SceneError(f"{src}: converge.members: expected a mapping with keys {list(_MEMBER_KEYS)}")
    unknown = sorted(set(members) - set(_MEMBER_KEYS))
    if unknown:
        raise SceneError(f"{src}: converge.members.{unknown[0]}: unknown key; known: {list(_MEMBER_KEYS)}")
    notes = spec.get("notes") or {}
    from ..mechanisms import MECHANISMS
    if not isinstance(notes, dict) or any(m not in MECHANISMS or not isinstance(t, str) for m, t in notes.items()):
        raise SceneError(f"{src}: converge.notes: expected a mapping mechanism -> text, got {notes!r}")
    out = dict(preset=name, levels={k: tuple(v) for k, v in levels.items()}, order=order,
               source=str(spec.get("source", "")), notes=dict(notes))
    if members:
        key = members.get("key")
        if not isinstance(key, str):
            raise SceneError(f"{src}: converge.members.key: expected a dotted scene key, got {key!r}")
        check_dotted_key(src, "converge.members.key", key)
        eps = members.get("relative")
        if not isinstance(eps, list) or len(eps) < 3:
            raise SceneError(f"{src}: converge.members.relative: expected a list of at least 3 perturbations "
                             f"(the first 0), got {eps!r}")
        eps = tuple(_number(src, "converge.members.relative", e) for e in eps)
        if eps[0] != 0 or len(set(eps)) != len(eps) or any(abs(e) >= 1e-3 for e in eps):
            raise SceneError(f"{src}: converge.members.relative: {list(eps)}: the first must be 0, the others "
                             "distinct and below 1e-3 in size (a perturbation, not another scene)")
        mechs = members.get("mechanisms")
        if not isinstance(mechs, list) or not mechs or any(m not in MECHANISMS for m in mechs):
            raise SceneError(f"{src}: converge.members.mechanisms: expected a list of mechanisms from "
                             f"{sorted(MECHANISMS)}, got {mechs!r}")
        out.update(member_key=key, members=eps, member_mechanisms=tuple(mechs))
        if any(k in members for k in ("first", "add", "tolerance")):
            out.update(_adaptive(src, members, len(eps)))
    return Convergence(**out)


def _adaptive(src: str, members: dict, most: int) -> dict:
    """The adaptive members' ``first``, ``add`` and ``tolerance``, checked."""
    first, add = members.get("first", most), members.get("add", 2)
    for name, v, lo in (("first", first, 3), ("add", add, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= most:
            raise SceneError(f"{src}: converge.members.{name}: {v!r} is out of range; allowed an integer in "
                             f"[{lo}, {most}] (the number of members in converge.members.relative)")
    tol = _number(src, "converge.members.tolerance", members.get("tolerance"))
    if not 0 < tol < 1:
        raise SceneError(f"{src}: converge.members.tolerance: {tol!r} is out of range; allowed (0, 1) "
                         "(a fraction of max(|u_mean|, 0.1 U))")
    return dict(members_first=first, members_add=add, members_tolerance=tol)
