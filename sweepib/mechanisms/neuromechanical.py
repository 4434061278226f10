"""Neuromechanical pumping: a FitzHugh-Nagumo action potential from an
off-centre pacemaker sets the stiffness of muscle springs joining facing
heart-wall points (docs/guide/model.md). The wall is otherwise passive.

One FHN cable spans the heart section, s in [0, L]. Scales: length
ell = L / fhn_length (m per FHN length unit); time tau (s per FHN time unit)
= T / fhn_period in ``coupled`` mode (conduction keeps pace with the beat),
fixed at (1 / f_ref) / fhn_period in ``constant`` mode (only the pacemaker
period T / tau changes). Muscle stiffness k_e = k_muscle max(v, 0)^4 on a
spring of rest length (1 - c) d.

``k_muscle: auto`` (the default) takes k_muscle from the grid spacing h by
the law calibrated for the requested contraction (0.80): the same k_muscle contracts
the heart further on finer grids (0.78 at 128^2, 0.87 at 512^2 for 4e3), so
one value cannot give the requested 0.80 on every grid. ``k_muscle: calibrate``
finds the value for each scene (its Wo too) by short runs: :mod:`sweepib.run.calibration`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..scene.fields import choice, pair, ranged
from ..analysis.fronts import front_speeds
from .fhn import FHNCable
from ..core.forces import MuscleForce
from . import register
from .base import Mechanism, fits_inside




# k_muscle (N/m^3) giving a peak contraction of 0.80 at Wo = 1, f = 1 Hz under the divergence-free
# coupling: k = K_INF + K_AMP (h / H_REF)^K_POW, least squares over 128^2-512^2 (docs/studies/contraction.md,
# validation/contraction.py; within 3.3 % of each grid's measured value).
K_INF, K_AMP, K_POW = 2005.0, 1221.0, 1.63
H_REF = 5.0e-4 / 256
# The geometry that calibration saw (the SPEC's tube, d = 3.5e-5 m); 'auto' refuses a tube diameter more
# than AUTO_FACTOR from it: at 20x the size the law's k_muscle (with the SPEC's wall stiffnesses) crumples
# the heart wall through the pericardium (issue 42).
D_CALIBRATED, AUTO_FACTOR = 3.5e-5, 2.0


def k_muscle_auto(h: float) -> float:
    """The calibrated k_muscle at grid spacing ``h`` (m), to 3 significant figures (the law's own
    accuracy is 3 %). Measured under the divergence-free coupling, the scene's: under delta the
    same k contracts the 128^2 heart about 0.02 further (docs/studies/calibration.md)."""
    return float(f"{K_INF + K_AMP * (h / H_REF) ** K_POW:.3g}")


@dataclass(frozen=True)
class NeuromechanicalParams:
    conduction: str = choice("coupled", ("coupled", "constant"),
                             "coupled: FHN clock scales with the period; constant: fixed at its f_ref value")
    f_ref: float = ranged(1.0, 0, 1000, "frequency (Hz) whose period fixes the constant-mode clock", lo_open=True)
    pacemaker: float = ranged(0.2, 0, 1, "pacemaker centre / L, from the inflow end (0) to the outflow end (1)", hi_open=True, lo_open=True)
    patch_width: float = ranged(0.025, 0, 0.5, "pacemaker patch width / L", lo_open=True)
    k_muscle: float | str = ranged(
        "auto", 0, math.inf, choices=("auto", "calibrate"),
        doc="muscle stiffness k_m, N/m^3; 'auto': the law fitted for contraction 0.80 at Wo = 1 on each grid "
            "(k_muscle_auto; docs/studies/contraction.md); 'calibrate': found for this scene by one-beat runs "
            "so its first beat contracts structure.contraction +- 0.02, cached "
            "(sweepib.run.calibration; docs/studies/calibrate_wo.md)")
    D: float = ranged(100.0, 0, 1e4, "FHN diffusivity (FHN length^2 / FHN time)", lo_open=True)
    a: float = ranged(0.1, 0, 0.5, "FHN threshold", hi_open=True, lo_open=True)
    eps: float = ranged(0.005, 0, 1, "FHN recovery rate (see sweepib.mechanisms.fhn for why not 0.1)", lo_open=True)
    gamma: float = ranged(0.5, 0, 100, "FHN recovery decay", lo_open=True)
    fhn_nodes: int = ranged(1001, 3, 100000, "FHN grid nodes along the section", lo_open=True)
    fhn_length: float = ranged(2000.0, 0, 1e7, "section length in FHN length units", lo_open=True)
    fhn_period: float = ranged(480.0, 0, 1e7, "FHN time units per period (at f_ref in constant mode)", lo_open=True)
    stimulus: float = ranged(0.5, 0, 100, "pacemaker current I", lo_open=True)
    stimulus_duration: float = ranged(5.0, 0, 1e6, "stimulus window, FHN time units", lo_open=True)
    excitable: tuple = pair((0.0, 1.0), 0, 1, "excitable part of the cable [start, end] / L; outside it v = w = 0 "
                                               "(no muscle force), and the front stops at its edges", since=2)
    cable_ends: str = choice("no_flux", ("no_flux", "rest"),
                             "the cable's ends (the excitable window's edges): no_flux, zero gradient; "
                             "rest, v = w = 0 there", since=2)


@register
class Neuromechanical(Mechanism):
    name = "neuromechanical"
    Params = NeuromechanicalParams
    pericardium_default = True
    variables = {
        "v": (("time", "fhn_node"), "1", "FHN potential v along the heart section"),
        "w": (("time", "fhn_node"), "1", "FHN recovery variable w"),
        "muscle_force": (("time",), "N/m", "total muscle tension (sum of |force| x ds over pairs)"),
        "activation_time": (("beat", "fhn_node"), "1", "first activation (v up through 0.5) per beat, t/T"),
        "cv_inflow": (("beat",), "m/s", "conduction velocity of the front toward the inflow end"),
        "cv_outflow": (("beat",), "m/s", "conduction velocity of the front toward the outflow end"),
        "arrival_inflow": (("beat",), "1", "activation time of the inflow end (of the excitable window), t/T after the beat's onset"),
        "arrival_outflow": (("beat",), "1", "activation time of the outflow end (of the excitable window), t/T after the beat's onset"),
    }

    @classmethod
    def validate(cls, scene):
        p = scene.mechanism.params
        d = scene.structure.diameter
        if p.k_muscle == "auto" and not D_CALIBRATED / AUTO_FACTOR <= d <= D_CALIBRATED * AUTO_FACTOR:
            raise SceneError(
                f"mechanism.k_muscle: 'auto' is calibrated for a tube diameter of {D_CALIBRATED:g} m and allowed "
                f"for diameters in [{D_CALIBRATED / AUTO_FACTOR:g}, {D_CALIBRATED * AUTO_FACTOR:g}] m; "
                f"structure.diameter {d:g} m is {d / D_CALIBRATED:.3g}x it: give k_muscle in N/m^3 (and "
                "k_target, k_spring, k_beam) calibrated for this size (e.g. sweeps/scenes/ciona.yaml)")
        lo, hi, *_, why = cls.effective_ranges({"patch_width": p.patch_width})["pacemaker"]
        if not (lo < p.pacemaker < hi):
            raise SceneError(f"mechanism.pacemaker: {p.pacemaker:g} is out of range; allowed ({lo:g}, {hi:g}) ({why})")
        if p.stimulus_duration >= cls.stimulus_period(scene):
            raise SceneError(f"mechanism.stimulus_duration: {p.stimulus_duration:g} must be shorter than "
                             f"the pacemaker period ({cls.stimulus_period(scene):g} FHN time units)")

    @classmethod
    def effective_ranges(cls, given):
        ranges = fits_inside("pacemaker", "patch_width", given, cls)
        window = cls.given_window(given)
        if window != (0.0, 1.0):   # the patch must also lie inside the excitable window
            lo, hi, lo_open, hi_open, why = ranges["pacemaker"]
            w = cls.given_value(given, "patch_width", 0.0, 1.0)
            ranges["pacemaker"] = (max(lo, window[0] + 0.5 * w), min(hi, window[1] - 0.5 * w), True, True,
                                   f"patch_width {w:g} must fit inside the excitable window "
                                   f"[{window[0]:g}, {window[1]:g}]")
        return ranges

    @classmethod
    def given_window(cls, given) -> tuple:
        """``given['excitable']`` if it is a valid [start, end], else the default (its own check reports it)."""
        v = given.get("excitable")
        if (isinstance(v, (list, tuple)) and len(v) == 2
                and all(isinstance(e, (int, float)) and not isinstance(e, bool) for e in v)
                and 0 <= v[0] < v[1] <= 1):
            return float(v[0]), float(v[1])
        return 0.0, 1.0

    @staticmethod
    def time_scale(scene) -> float:
        """tau, s per FHN time unit."""
        p = scene.mechanism.params
        T = scene.period if p.conduction == "coupled" else 1.0 / p.f_ref
        return T / p.fhn_period

    @staticmethod
    def stiffness(scene) -> float:
        """k_muscle, N/m^3: the scene's number, or the calibrated law's at its grid for 'auto'.
        'calibrate' is resolved to a number before the model is built (sweepib.run.calibration)."""
        k = scene.mechanism.params.k_muscle
        if k == "calibrate":
            raise SceneError("mechanism.k_muscle: 'calibrate' is resolved by the run (sweepib.run.calibration."
                             "resolve), not by the model")
        return k_muscle_auto(scene.grid.h) if k == "auto" else k

    @classmethod
    def stimulus_period(cls, scene) -> float:
        return scene.period / cls.time_scale(scene)

    def __init__(self, scene, structure):
        super().__init__(scene, structure)
        p = scene.mechanism.params
        L = scene.structure.length
        self.ell = L / p.fhn_length
        self.tau = self.time_scale(scene)
        self.cable = FHNCable(
            n_nodes=p.fhn_nodes, length=p.fhn_length, D=p.D, a=p.a, eps=p.eps, gamma=p.gamma,
            pacemaker=p.pacemaker, patch_width=p.patch_width, stimulus=p.stimulus,
            stimulus_duration=p.stimulus_duration, stimulus_period=self.stimulus_period(scene),
            first_stimulus=0.0, excitable=p.excitable, ends=p.cable_ends)
        st = structure
        inner = slice(1, len(st.s_heart) - 1)
        self.pairs = np.column_stack([st.heart_bottom[inner], st.heart_top[inner]])
        self.s_fhn = st.s_heart[inner] / self.ell  # wall stations in FHN length units
        self._v = np.empty(len(self.s_fhn))
        rest = (1 - scene.structure.contraction) * scene.structure.diameter + 2 * st.offset
        self.k_muscle = self.stiffness(scene)
        self.muscle = MuscleForce(self.pairs, np.full(len(self.pairs), rest), self.k_muscle)
        self.forces = [self.muscle]
        self.ds = st.ds

    def update(self, t, X):
        dt_f = t / self.tau - self.cable.t
        if dt_f > 0:
            self.cable.advance(dt_f)
        v = self.cable.v_at(self.s_fhn, self._v)
        np.maximum(v, 0.0, out=self.muscle.k)
        self.muscle.k **= 4
        self.muscle.k *= self.k_muscle

    def coords(self):
        return {"fhn_s": (("fhn_node",), self.cable.x * self.ell,
                          {"units": "m", "long_name": "arclength of FHN nodes from the inflow end"})}

    def record(self, X):
        d = X[self.pairs[:, 1]] - X[self.pairs[:, 0]]
        stretch = np.abs(np.linalg.norm(d, axis=1) - self.muscle.rest)
        return {"v": self.cable.v.astype(np.float32), "w": self.cable.w.astype(np.float32),
                "muscle_force": float(np.sum(self.muscle.k * stretch) * self.ds)}

    def summary(self):
        T = self.scene.period
        c = self.cable
        times = c.beat_activation_times  # (beat, node) FHN time
        onset = np.arange(len(times))[:, None] * c.stimulus_period
        out = {"activation_time": times * self.tau / T}
        cv_in, cv_out, arr_in, arr_out = [], [], [], []
        win = slice(c.i0, c.i1 + 1)   # the excitable window (the whole cable by default): its ends are the cable's
        for k, row in enumerate(times):
            left, right = front_speeds(row[win], c.x[win], c.x_pacemaker)
            cv_in.append(left * self.ell / self.tau)
            cv_out.append(right * self.ell / self.tau)
            # arrival at each end of the window; with resting ends, at the outermost node the front reached
            seen = np.flatnonzero(np.isfinite(row[win])) + c.i0
            i_in, i_out = (c.i0, c.i1) if c.ends == "no_flux" or not seen.size else (seen[0], seen[-1])
            arr_in.append((row[i_in] - onset[k, 0]) * self.tau / T)
            arr_out.append((row[i_out] - onset[k, 0]) * self.tau / T)
        out.update(cv_inflow=np.array(cv_in), cv_outflow=np.array(cv_out),
                   arrival_inflow=np.array(arr_in), arrival_outflow=np.array(arr_out))
        return out

    def state(self):
        c = self.cable
        return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(c).items()
                if k in ("v", "w", "t", "last_activation", "n_activations", "n_substeps",
                         "n_substeps_total", "n_beats", "_beat_times", "_beat_counts")}

    def set_state(self, state):
        if isinstance(state.get("_beat_times"), list):   # checkpoints from before the beat tables
            state = {**state, "n_beats": len(state["_beat_times"]),
                     **{k: np.array(state[k]).reshape(-1, self.cable.n_nodes) for k in ("_beat_times", "_beat_counts")}}
        for k, v in state.items():
            cur = getattr(self.cable, k)
            if isinstance(cur, np.ndarray) and np.shape(v) == cur.shape:
                cur[...] = v
            else:   # a scalar, or beat tables grown past their first size
                setattr(self.cable, k, v.copy() if isinstance(v, np.ndarray) else v)

    def attrs(self):
        return {"fhn_substeps_total": int(self.cable.n_substeps_total),
                "fhn_dt_sub_max": float(self.cable.dt_sub_max * self.tau),
                "fhn_time_scale": self.tau, "fhn_length_scale": self.ell,
                "k_muscle": self.k_muscle}   # the value used (the scene may say 'auto')
