"""Contraction-wave fronts: found on a wall kymograph (gap per station and
time; the tracking is :mod:`.crossings`) and fitted to speeds on each side
of the initiation site, with the reason when there is none; the prescribed
peristaltic wave's exact speed; and the FHN cable's conduction speeds from
activation times. Pure NumPy."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .crossings import beat_fronts, level_crossings, link_fronts

__all__ = ["WaveFronts", "kymograph_fronts", "peristaltic_wave_speed",
           "NO_FRONT_REASONS", "no_front_reason", "front_speeds", "arrival_times"]


_REFERENCES = ("section", "station")
#: Stations whose own peak contraction is below this fraction of the record's
#: peak are not activated (``reference="station"``).
_MIN_ACTIVATION = 0.1
#: Slowest front followed, in section lengths per period: a slower one would
#: take more than 5 periods to cross, and its neighbouring stations' fronts
#: could not be told from the next beat's.
_MIN_SPEED = 0.2
#: Fraction of a front's way, at each end, left out of its speed fit: a
#: station at the edge of a contraction (a prescribed bump arriving at the end
#: of the section, a pinch rising in place) reaches its own half peak early.
_END_TRIM = 0.1
#: How much earlier (in output intervals) a station's front may arrive than
#: its neighbour's nearer the site: the interpolated crossing times carry
#: errors far below one interval.
_LATE = 0.25
#: Peak contraction (of d) below which the wall does not contract.
_CONTRACTS = 1e-3

#: Why a kymograph gave no front speed, by code (0: it gave one). Stored in
#: run files as the code (``wave_reason``); the text is this table's.
NO_FRONT_REASONS = (
    "",
    "no complete beat in the record",
    "the heart wall does not contract",
    "the contraction rises in place: no front travels the minimum extent from where it starts",
    "the fronts found are not straight lines in (s, t): R² below the minimum on both sides",
    "a front on half of the beats or fewer",
)


def no_front_reason(code) -> str:
    """The text of a :data:`NO_FRONT_REASONS` code ('' for 0; the code itself if unknown or NaN)."""
    try:
        return NO_FRONT_REASONS[int(code)]
    except (ValueError, TypeError, IndexError):
        return f"no front (reason code {code})"


@dataclass(frozen=True)
class WaveFronts:
    """Contraction-wave fronts found on a kymograph, per beat and summarised.

    Per-beat arrays have shape (n_beat,) unless stated; speeds are signed
    (m/s, positive = towards larger s, i.e. towards the outflow end) and
    ``nan`` where the side does not count as a front (see
    :func:`kymograph_fronts`). Summary scalars are medians over the beats
    where the side counts.

    Attributes
    ----------
    s : (n_s,) float64, m
        Wall stations.
    beat_start : (n_beat,) float64, s
        Start of each beat (window start with ``period``, else the time of
        its front's origin).
    front_time : (n_beat, n_s) float64, s
        Front arrival time per beat and station (absolute time); ``nan``
        where the beat's front did not reach the station.
    beat_s_init : (n_beat,) float64, m
        Initiation site: the station where the beat's front starts.
    beat_left_speed, beat_right_speed : (n_beat,) float64, m/s
        Front speed on s < s_init (negative when travelling towards s = 0)
        and on s > s_init (positive when travelling towards s = L).
    beat_left_r2, beat_right_r2 : (n_beat,) float64
        Coefficient of determination of each side's linear fit.
    beat_left_n, beat_right_n : (n_beat,) int64
        Stations used in each side's fit.
    beat_left_reach, beat_right_reach : (n_beat,) float64, m
        How far each side's front travels from the initiation site.
    beat_bidirectional : (n_beat,) bool
        Both sides count, travelling away from the initiation site.
    s_init : float, m
        Median initiation site.
    left_speed, right_speed : float, m/s
        Median signed speeds over the beats where the side counts; ``nan``
        when it counts on half of the beats or fewer.
    bidirectional : bool
        True when more than half of the beats are bidirectional.
    wave_speed : float, m/s
        max(|left_speed|, |right_speed|) over the sides that count: the
        faster front; ``nan`` when no side counts (then ``reason`` says why).
    reason_code : int
        0 when ``wave_speed`` is measured, else the index of its reason in
        :data:`NO_FRONT_REASONS`.
    """

    s: np.ndarray
    beat_start: np.ndarray
    front_time: np.ndarray
    beat_s_init: np.ndarray
    beat_left_speed: np.ndarray
    beat_right_speed: np.ndarray
    beat_left_r2: np.ndarray
    beat_right_r2: np.ndarray
    beat_left_n: np.ndarray
    beat_right_n: np.ndarray
    beat_left_reach: np.ndarray
    beat_right_reach: np.ndarray
    beat_bidirectional: np.ndarray
    s_init: float
    left_speed: float
    right_speed: float
    bidirectional: bool
    wave_speed: float
    reason_code: int

    @property
    def n_beat(self) -> int:
        """Number of beats analysed."""
        return int(self.beat_start.size)

    @property
    def reason(self) -> str:
        """Why no front speed was measured ('' when one was)."""
        return no_front_reason(self.reason_code)


def _fit_side(s: np.ndarray, tf: np.ndarray, min_stations: int) -> tuple[float, float, int]:
    """Speed (m/s), R² and station count of a front t_f(s) = a + s / v."""
    ok = np.isfinite(tf)
    n = int(ok.sum())
    if n < min_stations:
        return np.nan, np.nan, n
    x, y = s[ok], tf[ok]
    xm, ym = x.mean(), y.mean()
    sxx = np.sum((x - xm) ** 2)
    syy = np.sum((y - ym) ** 2)
    sxy = np.sum((x - xm) * (y - ym))
    if sxx == 0 or syy == 0 or sxy == 0:
        return np.nan, np.nan, n
    slowness = sxy / sxx  # s/m
    r2 = sxy**2 / (sxx * syy)
    return float(1.0 / slowness), float(r2), n


def _check(s, t, gap, threshold, reference):
    if reference not in _REFERENCES:
        raise ValueError(f"unknown reference {reference!r}; known: {', '.join(_REFERENCES)}")
    if not 0 < threshold < 1:
        raise ValueError(f"threshold must be in (0, 1), got {threshold}")
    s = np.asarray(s, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    gap = np.asarray(gap, dtype=np.float64)
    if s.ndim != 1 or t.ndim != 1 or gap.shape != (t.size, s.size):
        raise ValueError(
            f"need s (n_s,), t (n_time,) and gap (n_time, n_s); got {s.shape}, {t.shape}, {gap.shape}"
        )
    if t.size < 3 or not np.all(np.diff(t) > 0):
        raise ValueError("t must hold at least 3 strictly increasing times")
    if s.size < 2 or not np.all(np.diff(s) > 0):
        raise ValueError("s must hold at least 2 strictly increasing stations")
    return s, t, gap


def kymograph_fronts(
    s: np.ndarray,
    t: np.ndarray,
    gap: np.ndarray,
    period: float | None = None,
    threshold: float = 0.5,
    *,
    reference: str = "section",
    t_origin: float = 0.0,
    init_exclusion: float = 0.0,
    min_stations: int = 3,
    min_r2: float = 0.8,
    min_extent: float = 0.0,
) -> WaveFronts:
    """Find contraction-wave fronts on a kymograph and fit their speeds.

    A station's front is the time its contraction 1 - gap rises through a
    level (``threshold`` x a reference peak), linearly interpolated between
    samples. Fronts at neighbouring stations that are each other's nearest
    in time, at most ds / (0.2 L / T) apart, belong to one travelling front
    (a chain over consecutive stations), so waves that overlap in time (a
    new one starting before the last has left) stay apart. Each beat keeps
    its longest chain; the chain starts at its earliest station (the
    initiation site), and on each side of it the speed is fitted by least
    squares as t_f = a + s / v (time regressed on position: the stations are
    exact, the times carry the sampling error). A side counts as a front
    when it has ``min_stations`` stations, R² >= ``min_r2``, travels away
    from the site (its times grow with the distance from the site, within a
    quarter of an output interval) and reaches ``min_extent`` from it.

    Parameters
    ----------
    s : (n_s,) float64, m
        Wall stations along the heart section, strictly increasing.
    t : (n_time,) float64, s
        Sample times, strictly increasing.
    gap : (n_time, n_s) float64, dimensionless
        Heart gap / d (1 = relaxed, 1 - c = fully contracted).
    period : float, optional, s
        Beat period T. Beat k holds the fronts that start in [t_origin + k T,
        t_origin + (k+1) T), for the complete periods the record covers.
        ``None``: every chain over at least half as many stations as the
        longest is a beat.
    threshold : float
        Level as a fraction of the reference peak.
    reference : {"section", "station"}
        ``"section"``: one level for every station, ``threshold`` x the
        record's peak contraction (a station that never contracts that far
        has no front). ``"station"``: each station's own peak over the record
        (for amplitude that varies along s); stations whose peak is below
        10 % of the record's are left out.
    t_origin : float, s
        Start of beat 0 when ``period`` is given.
    init_exclusion : float, m
        Stations closer than this to the initiation site are left out of
        both fits (e.g. a pacemaker patch that fires all at once).
    min_stations, min_r2, min_extent
        When a side counts as a front (above); ``min_extent`` (m) tells a
        wave leaving its site from a contraction rising in place (e.g. a
        prescribed bump starting next to the inflow end).

    Returns
    -------
    WaveFronts
        Per-beat front times, initiation sites, speeds and fit quality, their
        summary, and the reason when no front speed was measured.
    """
    s, t, gap = _check(s, t, gap, threshold, reference)
    times, active = _station_fronts(t, 1.0 - gap, threshold, reference)
    scale = period if period is not None else t[-1] - t[0]
    max_step = float(np.median(np.diff(s))) * scale / (_MIN_SPEED * (s[-1] - s[0]))
    beats, starts = beat_fronts(link_fronts(times, max_step), active, t, period, t_origin)

    n_beat = len(beats)
    front, s_init, speeds, r2s, counts, reach, steady = _fit_beats(
        s, beats, init_exclusion, min_stations, float(np.median(np.diff(t))))
    away = np.column_stack([speeds[:, 0] < 0, speeds[:, 1] > 0])
    good = np.isfinite(speeds) & (r2s >= min_r2) & (reach >= min_extent) & away & steady
    speeds = np.where(good, speeds, np.nan)
    left, right = (_nanmedian(speeds[:, k]) if 2 * good[:, k].sum() > n_beat else np.nan for k in (0, 1))
    sides = [abs(v) for v in (left, right) if np.isfinite(v)]
    if sides:
        code = 0
    elif n_beat == 0 or not any(beats):
        code = 1 if n_beat == 0 else 2
    else:
        code = 5 if good.any() else 4 if ((reach >= min_extent) & (counts >= min_stations)).any() else 3
    return WaveFronts(
        s=s, beat_start=starts, front_time=front, beat_s_init=s_init,
        beat_left_speed=speeds[:, 0], beat_right_speed=speeds[:, 1],
        beat_left_r2=r2s[:, 0], beat_right_r2=r2s[:, 1], beat_left_n=counts[:, 0], beat_right_n=counts[:, 1],
        beat_left_reach=reach[:, 0], beat_right_reach=reach[:, 1], beat_bidirectional=good[:, 0] & good[:, 1],
        s_init=_nanmedian(s_init), left_speed=left, right_speed=right,
        bidirectional=bool(2 * int((good[:, 0] & good[:, 1]).sum()) > n_beat),
        wave_speed=float(max(sides)) if sides else np.nan, reason_code=code,
    )


def _fit_beats(s, beats, init_exclusion, min_stations, dt):
    """Per beat (its chain: station -> front time): the front times over the
    stations, the initiation site (the earliest station) and, on each side of
    it (left, right), the fit of :func:`_fit_way` (speed, R², stations, reach,
    steady), stations within ``init_exclusion`` of the site left out."""
    n_beat = len(beats)
    front = np.full((n_beat, s.size), np.nan)
    s_init = np.full(n_beat, np.nan)
    speeds, r2s, reach = (np.full((n_beat, 2), np.nan) for _ in range(3))
    counts = np.zeros((n_beat, 2), dtype=np.int64)
    steady = np.zeros((n_beat, 2), dtype=bool)
    for b, chain in enumerate(beats):
        if not chain:
            continue
        js = np.fromiter(chain, dtype=np.int64)
        front[b, js] = [chain[j] for j in js]
        s_init[b] = s0 = s[js[int(np.argmin(front[b, js]))]]
        far = np.abs(s - s0) >= init_exclusion
        for side, mask in enumerate(((s < s0) & far, (s > s0) & far)):
            speeds[b, side], r2s[b, side], counts[b, side], reach[b, side], steady[b, side] = _fit_way(
                s, front[b], s0, mask, min_stations, dt)
    return front, s_init, speeds, r2s, counts, reach, steady


def _station_fronts(t, contraction, threshold, reference):
    """Each station's front times (list of arrays, s) and which stations contract (bool mask)."""
    peak = contraction.max(axis=0)
    top = float(peak.max())
    if reference == "section":
        levels = np.full(peak.size, threshold * top)
    else:
        levels = np.where(peak >= _MIN_ACTIVATION * top, threshold * peak, np.inf)
    active = (top > _CONTRACTS) & (peak >= levels)   # (an infinite level: never)
    times = [level_crossings(t, contraction[:, j], levels[j]) if active[j] else np.zeros(0) for j in range(peak.size)]
    return times, active


def _fit_way(s, front, s0, mask, min_stations, dt):
    """One side of a beat's front: speed (m/s), R², stations fitted, reach (m) and
    whether its times grow with the distance from ``s0``."""
    dist = np.abs(s - s0)
    on = mask & np.isfinite(front)
    reach = dist[on].max() if on.any() else 0.0
    # the steady front: not the first and last _END_TRIM of its way, where it starts and stops
    fit = mask & (dist >= _END_TRIM * reach) & (dist <= (1 - _END_TRIM) * reach)
    speed, r2, n = _fit_side(s[fit], front[fit], min_stations)
    order = front[fit][np.argsort(dist[fit])]
    order = order[np.isfinite(order)]
    return speed, r2, n, reach, bool(np.all(np.diff(order) >= -_LATE * dt))


def _nanmedian(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else np.nan


def peristaltic_wave_speed(length: float, width: float, duration: float, rise: float, fall: float) -> float:
    """Exact speed (m/s) of the prescribed peristaltic wave.

    The bump's centre travels from w/2 to L - w/2 while the amplitude is
    full, between the rise and the fall of its wave duration
    (:func:`sweepib.mechanisms.peristalsis.wave_amplitude`), so
    v = (L - w) / (D (1 - rise - fall)), with D = T in the coupled mode
    and 1 / f_ref in the constant one. ``length``, ``width`` in m,
    ``duration`` in s; ``rise``, ``fall`` fractions of D.
    """
    return (length - width) / (duration * (1.0 - rise - fall))


def _fit_speed(x, t):
    if x.size < 2 or not np.all(np.isfinite(t)):
        return np.nan
    return abs(_fit_side(x, t, 2)[0])


def front_speeds(t_act, x, x_pacemaker, skip_near=None, skip_far=None):
    """Conduction velocity of the two fronts from activation times.

    Fits activation time against position by least squares on each side of
    the pacemaker; the speed is the inverse slope. Near the pacemaker the
    front is still relaxing from the stimulus (about 15 sqrt(D) past the
    patch edge for 0.1 % accuracy) and within about 6 sqrt(D) of a no-flux
    end it speeds up, so a steady-speed measurement must skip both.

    Parameters
    ----------
    t_act : (n,) float64, FHN time
        Activation time per node for one beat (e.g. a row of
        ``FHNCable.beat_activation_times``).
    x : (n,) float64, FHN length
        Node positions, increasing.
    x_pacemaker : float, FHN length
    skip_near, skip_far : float, FHN length, optional
        Distance dropped next to the pacemaker and next to each end;
        default 25 % and 10 % of that side's length (a mean conduction
        velocity, not a steady-front one, on short sides).

    Returns
    -------
    c_left, c_right : float, FHN length / FHN time
        Positive speeds of the front going to node 0 and to node n-1; NaN
        when the fit window is empty or has a node that never activated.
    """
    t_act = np.asarray(t_act, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    speeds = []
    for end in (x[0], x[-1]):
        side = abs(x_pacemaker - end)
        near = 0.25 * side if skip_near is None else skip_near
        far = 0.1 * side if skip_far is None else skip_far
        dist_p = np.abs(x - x_pacemaker)
        on_side = (x <= x_pacemaker) if end == x[0] else (x >= x_pacemaker)
        sel = on_side & (dist_p >= near) & (dist_p <= side - far)
        speeds.append(_fit_speed(x[sel], t_act[sel]))
    return speeds[0], speeds[1]


def arrival_times(t_act):
    """Activation time at the inflow end (node 0) and outflow end (node n-1).

    Parameters
    ----------
    t_act : (n,) float64, FHN time

    Returns
    -------
    t_left, t_right : float, FHN time (NaN if that end never activated)
    """
    t_act = np.asarray(t_act, dtype=np.float64)
    return float(t_act[0]), float(t_act[-1])
