"""FitzHugh–Nagumo excitable cable (SPEC §5, neuromechanical mechanism).

Model, dimensionless::

    v_t = D v_xx + v (1 - v)(v - a) - w + I(x, t)
    w_t = eps (v - gamma w)

with no-flux ends, explicit Euler in time and centred differences in space
(the paper's scheme), on a node-centred grid ``x_i = i dx``, ``i = 0 .. n-1``,
``dx = length / (n - 1)``; node 0 sits at the inflow end (s = 0).

Only the excitable window ``[start, end]`` (fractions of the length; the
whole cable by default) evolves; outside it the cable is held at rest
(v = w = 0), so a front stops at the window's edges. The window's edge nodes
are the cable's ends: ``ends = "no_flux"`` (zero gradient, a mirror ghost)
or ``"rest"`` (v = w = 0 there, the edge of resting tissue).

Units
-----
Everything here is dimensionless: potential ``v`` and recovery ``w`` are pure
numbers (rest 0, excited ~1); the cable coordinate ``x`` is in FHN length
units, time ``t`` in FHN time units, ``D`` in length² / time, speeds in
length / time. The caller maps to SI with one length scale ``ell`` (m per
FHN length, normally ``L_section / length``) and one time scale ``tau``
(s per FHN time): ``s = ell x``, ``t_phys = tau t``, ``c_phys = c ell / tau``.
In the ``coupled`` conduction mode ``tau = T / stimulus_period`` (FHN time
scales with the period); in ``constant`` mode ``tau`` is fixed at its 1 Hz
value and only ``stimulus_period = T / tau`` changes.

Defaults
--------
Measured in tests/test_fhn.py (the table of defaults: docs/studies/defaults.md).

- ``eps = 0.005``: with ``a = 0.1, gamma = 0.5`` a travelling pulse exists only
  for ``eps`` below about 0.011 (SPEC's 0.1 carries none); half that limit
  gives a pulse at 0.91 of :func:`front_speed_bistable`, peak v ≈ 0.92,
  refractory for 160-170 time units.
- ``D = 100`` (mid-range of SPEC's 30-220), ``length = 2000`` (about 140 front
  widths ``sqrt(2 D)``): a localised contraction travelling along the section;
  with the pacemaker at 0.2 the fronts reach the ends after about 70 and 300
  time units, so ``stimulus_period = 480`` puts the far arrival at 0.63 T.
- ``n_nodes = 1001`` (dx = 2): front-speed error 0.11 % at D = 100, second
  order in dx.
- Pacemaker patch 0.025 of the length with ``I = 0.5`` for 5 time units
  nucleates a front over the whole D range.
"""

import math

import numpy as np

from ..kernels.fhn import NO_FLUX, REST, credit_beats, fhn_substeps_tracked, sample_linear

END_CONDITIONS = {"no_flux": NO_FLUX, "rest": REST}

__all__ = [
    "FHNCable",
    "front_speed_bistable",
]


def front_speed_bistable(D, a):
    """Analytic front speed of the bistable cable (eps = 0).

    ``v_t = D v_xx + v (1 - v)(v - a)`` has a travelling front of speed
    ``c = sqrt(D / 2) (1 - 2 a)`` into the rest state (for ``a < 1/2``).

    Parameters
    ----------
    D : float
        Diffusivity, FHN length² / FHN time.
    a : float
        Threshold, dimensionless.

    Returns
    -------
    float
        Speed, FHN length / FHN time.
    """
    return math.sqrt(D / 2.0) * (1.0 - 2.0 * a)


def _check_cable(n_nodes, length, D, pacemaker, stimulus_duration, stimulus_period, safety, dt_reaction_max,
                 excitable, ends) -> tuple[float, float]:
    """:class:`FHNCable`'s arguments checked (ValueError naming the bad one); the excitable window."""
    if n_nodes < 3:
        raise ValueError(f"n_nodes must be >= 3, got {n_nodes}")
    if not (length > 0 and D > 0):
        raise ValueError("length and D must be positive")
    if not 0.0 <= pacemaker <= 1.0:
        raise ValueError(f"pacemaker must be a fraction of the length, got {pacemaker}")
    if not stimulus_duration >= 0:
        raise ValueError("stimulus_duration must be >= 0")
    if not stimulus_period > stimulus_duration:
        raise ValueError("stimulus_period must exceed stimulus_duration")
    if not 0.0 < safety <= 1.0:
        raise ValueError(f"safety must be in (0, 1], got {safety}")
    if not dt_reaction_max > 0:
        raise ValueError("dt_reaction_max must be positive")
    start, end = (float(e) for e in excitable)
    if not 0.0 <= start < end <= 1.0:
        raise ValueError(f"excitable must be [start, end] with 0 <= start < end <= 1, got {list(excitable)}")
    if ends not in END_CONDITIONS:
        raise ValueError(f"ends must be one of {sorted(END_CONDITIONS)}, got {ends!r}")
    return start, end


class FHNCable:
    """One FitzHugh–Nagumo cable with a periodic pacemaker.

    Parameters
    ----------
    n_nodes : int
        Grid nodes, both ends included (``dx = length / (n_nodes - 1)``).
    length : float
        Cable length, FHN length units.
    D : float
        Diffusivity, FHN length² / FHN time.
    a, eps, gamma : float
        Threshold, recovery rate, recovery decay (dimensionless). See the
        module docstring for why ``eps`` defaults to 0.005, not 0.1.
    pacemaker : float
        Centre of the pacemaker patch, fraction of ``length`` from node 0.
    patch_width : float
        Width of the patch, fraction of ``length``; nodes with
        ``|x - x_pacemaker| <= patch_width * length / 2`` receive current.
    stimulus : float
        Pacemaker current ``I`` inside the patch, dimensionless.
    stimulus_duration : float
        Length of each stimulus window, FHN time.
    stimulus_period : float
        Time between stimulus onsets, FHN time (``math.inf``: fire once).
    first_stimulus : float
        Onset of the first window, FHN time. Windows are
        ``[first + k period, first + k period + duration)``, k = 0, 1, ...
    threshold : float
        A node activates when v crosses it upwards.
    safety : float
        Fraction of the diffusive Euler limit used for the sub-step.
    dt_reaction_max : float
        Upper bound on the sub-step from the reaction terms, FHN time.
    excitable : (float, float)
        The excitable window ``[start, end]``, fractions of ``length``; its
        nodes are those at ``start * length <= x <= end * length``. Outside
        it v = w = 0 at all times. The pacemaker patch must lie inside it.
    ends : str
        Condition at the window's edge nodes: ``"no_flux"`` (v_x = 0) or
        ``"rest"`` (v = w = 0).

    Attributes
    ----------
    x : (n_nodes,) float64, FHN length
        Node positions.
    v, w : (n_nodes,) float64, dimensionless
        State; start at rest (0).
    t : float, FHN time
        Clock.
    dt_sub_max : float, FHN time
        Largest sub-step allowed (see ``advance``).
    n_substeps : int
        Sub-steps taken by the most recent ``advance`` call.
    n_substeps_total : int
        Sub-steps taken since construction.
    last_activation : (n_nodes,) float64, FHN time
        Most recent upward threshold crossing per node, NaN before the first.
    n_activations : (n_nodes,) int64
        Upward crossings per node since construction.
    i0, i1 : int
        First and last node of the excitable window.
    """

    def __init__(self, n_nodes=1001, length=2000.0, D=100.0, a=0.1, eps=0.005,
                 gamma=0.5, pacemaker=0.2, patch_width=0.025, stimulus=0.5,
                 stimulus_duration=5.0, stimulus_period=480.0,
                 first_stimulus=0.0, threshold=0.5, safety=0.5,
                 dt_reaction_max=0.05, excitable=(0.0, 1.0), ends="no_flux"):
        start, end = _check_cable(n_nodes, length, D, pacemaker, stimulus_duration, stimulus_period, safety,
                                  dt_reaction_max, excitable, ends)

        self.n_nodes = int(n_nodes)
        self.length = float(length)
        self.D, self.a, self.eps, self.gamma = float(D), float(a), float(eps), float(gamma)
        self.dx = self.length / (self.n_nodes - 1)
        self.x = self.dx * np.arange(self.n_nodes)
        self.x_pacemaker = pacemaker * self.length
        self.stimulus_duration = float(stimulus_duration)
        self.stimulus_period = float(stimulus_period)
        self.first_stimulus = float(first_stimulus)
        self.threshold = float(threshold)
        # Explicit Euler on D v_xx is stable for dt <= dx²/(2D); the reaction
        # has |f'(v)| <= ~1.5 on the orbit (Euler-stable below ~1.3), so the
        # reaction cap is about accuracy: 0.05 keeps the Euler error per
        # upstroke at the percent level when the grid is coarse or D small.
        self.dt_sub_max = min(safety * self.dx ** 2 / (2.0 * self.D),
                              float(dt_reaction_max))

        in_patch = np.abs(self.x - self.x_pacemaker) <= 0.5 * patch_width * self.length
        if not in_patch.any():
            raise ValueError("pacemaker patch covers no node; widen it or refine the grid")
        self.patch = in_patch
        # the window's nodes (the tolerance keeps a node that sits on an edge up to round-off)
        tol = 1e-9
        self.i0 = int(math.ceil(start * (self.n_nodes - 1) - tol))
        self.i1 = int(math.floor(end * (self.n_nodes - 1) + tol))
        self.ends = ends
        self._ends = END_CONDITIONS[ends]
        live = (self.i0 + 1, self.i1 - 1) if ends == "rest" else (self.i0, self.i1)
        if live[1] - live[0] < 2:
            raise ValueError(f"the excitable window {list(excitable)} holds fewer than 3 live nodes; "
                             "widen it or refine the grid")
        patch_nodes = np.flatnonzero(in_patch)
        if patch_nodes[0] < live[0] or patch_nodes[-1] > live[1]:
            raise ValueError(f"the pacemaker patch (nodes {patch_nodes[0]}-{patch_nodes[-1]}) must lie inside "
                             f"the excitable window's live nodes {live[0]}-{live[1]}")
        # Earliest time after onset a wave can reach each node: no front
        # outruns 1.2 x the bistable speed for long (launch overshoot is
        # < 10 % and decays within ~5 sqrt(D); pulses with eps > 0 are
        # slower), and the no-flux speed-up only acts on the last ~6 sqrt(D).
        c_max = 1.2 * front_speed_bistable(self.D, self.a)
        dist = np.abs(self.x - self.x_pacemaker) - 0.5 * patch_width * self.length
        dist = np.maximum(dist - 6.0 * math.sqrt(self.D), 0.0)
        self._earliest_arrival = dist / c_max if c_max > 0 else np.zeros(self.n_nodes)
        self._I_on = np.where(in_patch, float(stimulus), 0.0)
        self._I_off = np.zeros(self.n_nodes)

        self.v = np.zeros(self.n_nodes)
        self.w = np.zeros(self.n_nodes)
        self._v_tmp = np.empty(self.n_nodes)
        self._w_tmp = np.empty(self.n_nodes)
        self.t = 0.0
        self.n_substeps = 0
        self.n_substeps_total = 0
        self.last_activation = np.full(self.n_nodes, np.nan)
        self.n_activations = np.zeros(self.n_nodes, dtype=np.int64)
        self._count_before = np.zeros(self.n_nodes, dtype=np.int64)    # advance()'s scratch
        # per beat (rows, grown by doubling; the first n_beats are used): first
        # activation time and activations of each node. 16 rows hold the beats
        # of any preset run, so the step loop never allocates for them.
        self.n_beats = 0
        self._beat_times = np.full((16, self.n_nodes), np.nan)
        self._beat_counts = np.zeros((16, self.n_nodes), dtype=np.int64)

    # -- stimulus ---------------------------------------------------------

    def _window(self, t):
        """(on, t_edge): stimulus state at t and the next time it changes."""
        t1, P, dur = self.first_stimulus, self.stimulus_period, self.stimulus_duration
        if t < t1:
            return False, t1
        if not math.isfinite(P):  # single stimulus (0 * inf would be NaN)
            return (True, t1 + dur) if t < t1 + dur else (False, math.inf)
        k = math.floor((t - t1) / P)
        while True:
            start = t1 + k * P
            if t < start + dur:
                if t >= start:
                    return True, start + dur
                return False, start
            if start + P > t:
                return False, start + P
            k += 1  # round-off put t at or past the next onset

    def stimulus_on(self, t=None):
        """True when the pacemaker current is on at time t (default: now)."""
        return self._window(self.t if t is None else t)[0]

    # -- time stepping ----------------------------------------------------

    def advance(self, dt):
        """Advance the cable by ``dt`` FHN time units.

        The interval is split at stimulus on/off edges, so each window
        delivers exactly ``stimulus * stimulus_duration`` whatever ``dt``.
        Each piece of length h takes ``n = ceil(h / dt_sub_max)`` equal
        Euler sub-steps, with::

            dt_sub_max = min(safety * dx² / (2 D), dt_reaction_max)

        (diffusive stability limit times a safety factor, and a cap from the
        reaction time scale). ``n_substeps`` records the count for this call.
        Upward threshold crossings are timed inside the sub-step. A crossing
        at node i is credited to the latest beat k whose wave could have got
        there: ``first_stimulus + k period + d_i / c_max <= t_cross``, with
        ``d_i`` the distance from the patch edge less ``6 sqrt(D)`` and
        ``c_max = 1.2 * front_speed_bistable(D, a)``. Waves do not overtake
        in 1D, so this is exact unless a wave arrives later than that bound
        by a whole period (a pulse at 0.9 c0 lags it by 0.27 d/c0).
        Several crossings of one node inside a single ``advance`` call keep
        only the last time (counts stay right).
        """
        if not dt >= 0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        t_end = self.t + dt
        count_before = self._count_before
        count_before[:] = self.n_activations
        n_total = 0
        t = self.t
        while t < t_end:
            on, edge = self._window(t)
            seg_end = min(edge, t_end)
            h = seg_end - t
            n_sub = max(1, math.ceil(h / self.dt_sub_max))
            fhn_substeps_tracked(
                self.v, self.w, self._v_tmp, self._w_tmp,
                self._I_on if on else self._I_off,
                self.D, self.a, self.eps, self.gamma, self.dx,
                h / n_sub, n_sub, t, self.threshold,
                self.last_activation, self.n_activations,
                self.i0, self.i1, self._ends)
            n_total += n_sub
            t = seg_end
        self.t = t_end
        self.n_substeps = n_total
        self.n_substeps_total += n_total
        self._record_beats()

    def _record_beats(self):
        # A crossing belongs to the latest beat whose wave could already have
        # reached the node, so a slow wave still travelling when the next
        # stimulus fires is not credited to the next beat.
        args = (self.n_activations, self._count_before, self.last_activation, self._earliest_arrival,
                self.first_stimulus, self.stimulus_period)
        need = credit_beats(*args, self._beat_times, self._beat_counts)
        if need > len(self._beat_times):
            rows = max(need, 2 * len(self._beat_times)) - len(self._beat_times)
            self._beat_times = np.vstack([self._beat_times, np.full((rows, self.n_nodes), np.nan)])
            self._beat_counts = np.vstack([self._beat_counts, np.zeros((rows, self.n_nodes), np.int64)])
            credit_beats(*args, self._beat_times, self._beat_counts)
        self.n_beats = max(self.n_beats, need)

    # -- diagnostics ------------------------------------------------------

    @property
    def beat_activation_times(self):
        """(n_beats, n_nodes) float64, FHN time: first activation per beat, NaN if none."""
        return self._beat_times[:self.n_beats].copy()

    @property
    def beat_activation_counts(self):
        """(n_beats, n_nodes) int64: upward threshold crossings per node per beat."""
        return self._beat_counts[:self.n_beats].copy()

    def v_at(self, s, out=None):
        """Potential interpolated linearly at cable positions s.

        Parameters
        ----------
        s : (m,) float64, FHN length
            Positions along the cable (clamped to ``[0, length]``).
        out : (m,) float64, optional
            Preallocated output; pass it in the time loop to avoid allocation.

        Returns
        -------
        (m,) float64, dimensionless
        """
        s = np.asarray(s, dtype=np.float64)
        if out is None:
            out = np.empty(s.shape)
        sample_linear(self.v, self.dx, s, out)
        return out


