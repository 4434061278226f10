"""Scene fields: the ranged and choice fields every scene section and mechanism
declares, and the check that builds a frozen dataclass from a mapping (its
errors name the dotted key, the value and the allowed range)."""
from __future__ import annotations

import math
from dataclasses import field, fields
from typing import Any

from ..errors import SceneError

INF = math.inf


def ranged(default, lo=-INF, hi=INF, doc="", *, lo_open=False, hi_open=False, choices=None, study="", since=1):
    """A float/int field with an allowed range (closed unless ``lo_open`` / ``hi_open``),
    or one of ``choices`` (words such as "auto") if given.
    ``study``: for a knob measured and not adopted, what the study found and its page
    (the scene-keys page lists such keys under "Study knobs"). ``since``: the digest
    version that added the key (:data:`sweepib.scene.schema.DIGEST_VERSION`)."""
    meta = dict(range=(lo, hi, lo_open, hi_open), doc=doc, study=study, since=since)
    if choices is not None:
        meta["choices"] = tuple(choices)
    return field(default=default, metadata=meta)


def pair(default, lo, hi, doc="", *, since=1):
    """A list of two numbers ``[start, end]`` in ``[lo, hi]`` with start < end."""
    return field(default=tuple(default), metadata=dict(range=(lo, hi, False, False), length=2, doc=doc,
                                                       since=since))


def choice(default, choices, doc="", *, study="", since=1):
    """A field restricted to a set of choices (``study``, ``since``: as for :func:`ranged`)."""
    return field(default=default, metadata=dict(choices=tuple(choices), doc=doc, study=study, since=since))


def flag(default, doc="", *, study="", since=1):
    """A bool field (``None`` too if the annotation allows it; ``study``, ``since``: as for :func:`ranged`)."""
    return field(default=default, metadata=dict(doc=doc, study=study, since=since))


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
            try:
                return True, float(value)
            except OverflowError:   # an int too large for a float: out of every range
                return True, INF if value > 0 else -INF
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


def show(value, width: int = 60) -> str:
    """``repr(value)`` cut to ``width`` characters, for messages (a huge int as its digit count)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10 ** 30:
        return f"an integer of {len(str(abs(value))) if abs(value) < 10 ** 4000 else 'over 4000'} digits"
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def show_key(key, width: int = 40) -> str:
    """A mapping key for messages: a string as it is, anything else as :func:`show` gives it."""
    if not isinstance(key, str) or not key.isprintable() or not key:
        return show(key, width)
    return key if len(key) <= width else key[:width - 3] + "..."


def _check_value(path: str, f, value, effective=None):
    """``value`` checked (and converted) for field ``f``; ``effective`` is
    ``(lo, hi, lo_open, hi_open, why)``, a narrower range than the field's
    that the other keys impose (:meth:`sweepib.mechanisms.base.Mechanism.effective_ranges`)."""
    given = value
    if f.metadata.get("length") is not None and not isinstance(value, (list, tuple)):
        raise SceneError(f"{path}: expected a list [start, end], got {show(value)} ({type(value).__name__})")
    ok, value = _type_ok(value, f.type)
    if not ok:
        raise SceneError(f"{path}: expected {f.type}, got {show(value)} ({type(value).__name__})")
    if value is None:
        return value
    choices = f.metadata.get("choices")
    rng = f.metadata.get("range")
    if isinstance(value, tuple) and f.metadata.get("length") is not None:
        return _check_pair(path, f, value)
    if isinstance(value, tuple):
        bad = [v for v in value if v not in choices]
        if bad:
            raise SceneError(f"{path}: unknown entries {show(bad)}; allowed: {list(choices)}")
        return value
    if isinstance(value, str):
        if choices is not None and value not in choices:
            also = f"a number in {_range_text(*rng)} or " if rng is not None else ""
            raise SceneError(f"{path}: {show(value)} is not allowed; give {also}one of {list(choices)}")
        return value
    if rng is not None and not isinstance(value, bool):
        why = ""
        if effective is not None:
            *rng, why = effective
        lo, hi, lo_open, hi_open = rng
        bad = (value < lo or value > hi or (lo_open and value == lo) or (hi_open and value == hi)
               or (isinstance(value, float) and not math.isfinite(value)))
        if bad:
            raise SceneError(f"{path}: {show(given)} is out of range; allowed {_range_text(*rng)}"
                             + (f" ({why})" if why else ""))
    return value


def _check_pair(path: str, f, value: tuple) -> tuple:
    """``value`` checked as a ``pair`` field: two numbers in the range, increasing."""
    n = f.metadata["length"]
    lo, hi, lo_open, hi_open = f.metadata["range"]
    allowed = f"{n} numbers [start, end] in {_range_text(lo, hi, lo_open, hi_open)}, start < end"
    nums = []
    for v in value:
        ok, v = _type_ok(v, "float")
        if not ok or v is None:
            raise SceneError(f"{path}: {show(list(value))} is not allowed; give {allowed}")
        nums.append(v)
    if len(nums) != n:
        raise SceneError(f"{path}: {show(list(value))} has {len(nums)} entries; give {allowed}")
    if any(not math.isfinite(v) or v < lo or v > hi for v in nums):
        raise SceneError(f"{path}: {show(list(value))} is out of range; allowed {allowed}")
    if not all(a < b for a, b in zip(nums, nums[1:])):
        raise SceneError(f"{path}: {show(list(value))}: start must be below end; allowed {allowed}")
    return tuple(nums)


def build_dataclass(cls, data: dict | None, path: str, effective: dict | None = None):
    """Build a frozen dataclass from a mapping, checking keys, types, ranges.

    ``effective``: field name -> ``(lo, hi, lo_open, hi_open, why)``, ranges
    narrower than the fields' own that the other keys impose."""
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise SceneError(f"{path}: expected a mapping, got {show(data)}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known), key=str)
    if unknown:
        raise SceneError(f"{path}.{show_key(unknown[0])}: unknown key; known keys: {sorted(known)}")
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _check_value(f"{path}.{name}", known[name], value, (effective or {}).get(name))
    return cls(**kwargs)
