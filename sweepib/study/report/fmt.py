"""How the report prints measured values: a cell is a number, a range of
numbers, or "n/a" with the reason beside it (never empty)."""
from __future__ import annotations

import itertools
import math

import numpy as np

NA = "n/a"


def finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def g(x, digits: int = 3) -> str:
    """``x`` to ``digits`` significant figures, or n/a."""
    return f"{float(x):.{digits}g}" if finite(x) else NA


def pm(cell, digits: int = 3) -> str:
    """A cube cell's u_mean with its band: 2.87 ± 0.15, or the value alone where it has none."""
    u = g(cell.u_mean, digits)
    err = cell.u_mean_error if "u_mean_error" in cell else None
    return f"{u} ± {float(err):.2g}" if err is not None and finite(err) else u


def pct(x) -> str:
    """A signed fraction as a percentage (+5.3 %), or n/a."""
    return f"{100 * float(x):+.1f} %" if finite(x) else NA


def nanmean(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.nanmean(a)) if np.isfinite(a).any() else math.nan


def nanmax(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.nanmax(a)) if np.isfinite(a).any() else math.nan


def value_range(values, fmt=g) -> str:
    """'a – b' over the finite values ('a' when one; n/a when none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return NA
    lo, hi = fmt(v.min()), fmt(v.max())
    return lo if lo == hi else f"{lo} – {hi}"


def distinct(items, fmt=g) -> str:
    """Distinct values as printed, in order, as one string (a range if many numbers)."""
    items = list(items)
    text = []
    for v in items:
        t = fmt(v) if isinstance(v, float) else str(v)
        if t not in text:
            text.append(t)
    if not text:
        return NA
    numbers = [float(v) for v in items if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if len(text) > 4 and len(numbers) == len(items):
        return f"{fmt(min(numbers))} – {fmt(max(numbers))} ({len(text)} values)"
    return ", ".join(text)


def combos(ds, dims):
    """Every combination of the coordinates of ``dims`` as a ``{dim: value}``."""
    for combo in itertools.product(*(ds[d].values.tolist() for d in dims)):
        yield dict(zip(dims, combo))


def nearest(values, target: float = 1.0):
    """The value of ``values`` nearest ``target`` (in log distance when all are positive)."""
    v = np.asarray(values, dtype=float)
    i = int(np.argmin(np.abs(np.log(v / target)) if (v > 0).all() else np.abs(v - target)))
    return values[i]
