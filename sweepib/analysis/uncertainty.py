"""Error bands of a cell's u_mean: the discretisation error from a grid ladder
(Richardson extrapolation with Roache's Grid Convergence Index, the ASME V&V 20
practice) and the statistical error from the scatter of perturbed members or
of a series' beats, each a 95 % half-width, combined in quadrature.

The laws, as used here (Celik et al. 2008, J. Fluids Eng. 130, 078001):

- three grids h1 < h2 < h3 with values f1, f2, f3: e21 = f2 - f1,
  e32 = f3 - f2, r21 = h2/h1, r32 = h3/h2; the observed order p solves
  p ln r21 = |ln|e32/e21| + ln((r21^p - s)/(r32^p - s))|, s = sign(e32/e21);
  the extrapolated value f1 + (f1 - f2)/(r21^p - 1); the fine-grid band
  GCI = Fs |e21| / (r21^p - 1) with Fs = 1.25;
- two grids: the same with a measured order p and Fs = 3;
- oscillatory convergence (s < 0): no order; the band is the ladder's range
  (max - min), twice the half-range Stern et al. (2001) take;
- a ladder that diverges (no positive order fits it) or an order outside ``p_range`` is
  clamped into it and the band's ``kind`` says so.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: two-sided 95 % quantiles of Student's t for 1-30 degrees of freedom
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
         2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
         2.045, 2.042)
Z975 = 1.959964

#: the safety factors of the GCI: three grids (observed order), two grids (assumed order)
SAFETY_THREE, SAFETY_TWO = 1.25, 3.0


def t975(df: float) -> float:
    """The two-sided 95 % quantile of Student's t with ``df`` degrees of
    freedom (table to 30, linearly interpolated for a fractional df, then
    the Cornish-Fisher expansion, within 1e-3 of the exact value there)."""
    if not df >= 1:
        return math.inf
    if df <= 30:
        lo = int(math.floor(df))
        if lo == df or lo == 30:
            return _T975[lo - 1]
        w = df - lo
        return (1 - w) * _T975[lo - 1] + w * _T975[lo]
    z = Z975
    return z + (z ** 3 + z) / (4 * df) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * df ** 2)


@dataclass(frozen=True)
class Band:
    """A 95 % error band of one value.

    ``value`` is the estimate the band is around (the finest grid's value
    for a ladder), ``error`` the half-width (NaN: no estimate), ``kind``
    how it was obtained, ``order`` the order used (NaN where none),
    ``extrapolated`` the Richardson value (NaN where none).
    """

    value: float
    error: float
    kind: str
    order: float = math.nan
    extrapolated: float = math.nan


def _observed_order(e21, e32, r21, r32, iterations=200) -> float:
    """p of the three-grid law for e32 / e21 > 0, by fixed-point iteration;
    negative where the ladder diverges (no positive p solves it)."""
    ratio = e32 / e21
    p = math.log(ratio) / math.log(r21)
    if math.isclose(r21, r32, rel_tol=1e-12):
        return p
    p = max(p, 1.0)
    for _ in range(iterations):
        rhs = math.log(ratio) + math.log((r21 ** p - 1) / (r32 ** p - 1))
        new = rhs / math.log(r21)
        if new <= 0:
            return new
        if abs(new - p) < 1e-12:
            break
        p = new
    return p


def gci(h, f, *, order: float | None = None, p_range=(0.5, 4.0)) -> Band:
    """The fine-grid band of a grid ladder.

    Parameters
    ----------
    h : sequence of float
        Cell sizes (any order; sorted finest first here).
    f : sequence of float
        The quantity on each grid (NaN: that level is missing).
    order : float, optional
        The measured order to use when only two levels exist (required then).
    p_range : (float, float)
        Orders outside it are clamped into it (``kind`` says so).
    """
    pairs = sorted((float(a), float(b)) for a, b in zip(h, f) if math.isfinite(float(b)))
    if not pairs:
        return Band(math.nan, math.nan, "no level finished")
    hs, fs = [p[0] for p in pairs], [p[1] for p in pairs]
    f1 = fs[0]
    if len(pairs) == 1:
        return Band(f1, math.nan, "one level: no grid error estimate")
    hs, fs = hs[:3], fs[:3]   # (a longer ladder: its three finest levels)
    if len(hs) == 2:
        if order is None:
            return Band(f1, math.nan, "two levels and no measured order")
        r = hs[1] / hs[0]
        e21 = fs[1] - f1
        err = SAFETY_TWO * abs(e21) / (r ** order - 1)
        return Band(f1, err, f"GCI, two levels, measured order {order:g}, Fs {SAFETY_TWO:g}", order,
                    f1 - e21 / (r ** order - 1))
    r21, r32 = hs[1] / hs[0], hs[2] / hs[1]
    e21, e32 = fs[1] - fs[0], fs[2] - fs[1]
    if e21 == 0.0 and e32 == 0.0:
        return Band(f1, 0.0, "GCI, three levels, identical values", math.nan, f1)
    if e21 == 0.0 or e32 / e21 < 0:
        return Band(f1, max(fs) - min(fs), "three levels, oscillatory: the ladder's range")
    p = _observed_order(e21, e32, r21, r32)
    kind = "GCI, three levels, observed order"
    if not p_range[0] <= p <= p_range[1]:
        kind = (f"GCI, three levels, observed order {p:.2g} clamped to {p_range[0]:g}-{p_range[1]:g}"
                + (" (the ladder diverges)" if p <= 0 else ""))
        p = min(max(p, p_range[0]), p_range[1])
    err = SAFETY_THREE * abs(e21) / (r21 ** p - 1)
    return Band(f1, err, kind, p, f1 - e21 / (r21 ** p - 1))


def mean_ci(x, *, correlated: bool = False) -> tuple[float, float, float]:
    """``(mean, 95 % half-width, effective n)`` of the mean of ``x``.

    ``correlated``: successive values are an AR(1) series (beats): the
    effective sample size is n (1 - r1) / (1 + r1) with r1 the lag-1
    autocorrelation (clipped to [0, 0.99]); otherwise n (independent members).
    """
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n < 2:
        return (float(x[0]) if n else math.nan), math.nan, float(n)
    m, sd = float(x.mean()), float(x.std(ddof=1))
    n_eff = float(n)
    if correlated and n > 2 and sd > 0:
        d = x - m
        r1 = float(np.dot(d[:-1], d[1:]) / np.dot(d, d))
        r1 = min(max(r1, 0.0), 0.99)
        n_eff = n * (1 - r1) / (1 + r1)
    return m, t975(max(n_eff - 1, 1.0)) * sd / math.sqrt(n_eff), n_eff


def member_halfwidth(x) -> float:
    """95 % half-width of the prediction of one more member from members ``x``
    (independent, normal): t(n-1) sd sqrt(1 + 1/n). This is the band of one
    run's value (e.g. the finest grid's, which has no members) against the
    ensemble's mean."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n < 2:
        return math.nan
    return t975(n - 1) * float(x.std(ddof=1)) * math.sqrt(1 + 1 / n)


def combine(*errors) -> float:
    """Independent 95 % half-widths combined in quadrature (NaN if any is NaN)."""
    return float(math.sqrt(sum(e * e for e in errors)))


def members_needed(values, *, first: int, add: int, tolerance: float, most: int) -> int:
    """How many members a cell runs when members are added until their band
    is within ``tolerance``: ``first`` to begin with, then ``add`` more at a
    time while every member so far has finished (``values[i]`` its u_mean,
    NaN if it failed; None if it has not run) and :func:`member_halfwidth` of
    the finished ones exceeds ``tolerance`` x max(|their mean|, 0.1) (u/U),
    never more than ``most``."""
    n = min(first, most)
    while n < most:
        done = list(values[:n]) + [None] * (n - len(values))
        if any(v is None for v in done):
            return n
        x = np.asarray(done, float)
        x = x[np.isfinite(x)]
        if len(x) >= 2 and member_halfwidth(x) <= tolerance * max(abs(float(x.mean())), 0.1):
            return n
        n = min(n + add, most)
    return n
