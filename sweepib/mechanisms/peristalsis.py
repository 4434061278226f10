"""Prescribed peristalsis: a travelling contraction wave on tethered walls."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..scene.fields import choice, flag, ranged
from . import register
from ..kernels.mechanisms import BUMPS, bump_slope, conserve_area, max_bump
from .base import WallTethers


@dataclass(frozen=True)
class PeristalsisParams:
    width: float = ranged(0.2, 0, 1, "bump width / L", lo_open=True)
    bump: str = choice("cosine", BUMPS, "cosine: (1 + cos(2 pi x / w)) / 2, C1; cos4: its square, C3 "
                                        "(docs/studies/wo8_ladder.md)",
                       study="cos4 is the smoother bump the Wo = 8 ladder tried against the beams' edge force; "
                             "the SPEC's wave is the cosine one (docs/studies/wo8_ladder.md)", since=2)
    wave: str = choice("coupled", ("coupled", "constant"),
                       "coupled: the wave crosses the section in one period; constant: at its f_ref speed")
    f_ref: float = ranged(1.0, 0, 1000, "frequency (Hz) whose period sets the constant-mode wave", lo_open=True)
    rise: float = ranged(0.1, 0, 0.5, "fraction of the wave duration spent contracting", lo_open=True)
    fall: float = ranged(0.1, 0, 0.5, "fraction of the wave duration spent relaxing", lo_open=True)
    k_drive: float | None = ranged(None, 0, math.inf, "tether stiffness of the moving targets (null: k_target)",
                                   lo_open=True)
    conserve_lumen: bool = flag(
        False, "dilate the rest of the heart section so the targets keep the loop's lumen area "
               "(the walls of a sealed incompressible loop cannot follow a wave that changes it: "
               "docs/studies/coupling.md)",
        study="the lumen-keeping wave of the coupling study; the SPEC's wave does not keep the lumen "
              "(docs/studies/coupling.md)")


def wave_amplitude(tau, duration, rise, fall):
    """Amplitude A in [0, 1] and travel progress in [0, 1] of one wave at its
    local time tau (s); zero outside [0, duration)."""
    if tau < 0 or tau >= duration:
        return 0.0, 0.0
    r, f = rise * duration, fall * duration
    if tau < r:
        A = 0.5 * (1 - math.cos(math.pi * tau / r))
    elif tau > duration - f:
        A = 0.5 * (1 + math.cos(math.pi * (tau - (duration - f)) / f))
    else:
        A = 1.0
    progress = min(max((tau - r) / (duration - r - f), 0.0), 1.0)
    return A, progress


@register
class Peristalsis(WallTethers):
    """Every heart-wall point follows a target displaced toward the centreline
    by a(s, t) = (c d / 2) A(t) g(s - s_c(t)) (docs/guide/model.md).

    That wave shrinks the loop's lumen by the bump's area (2 % at c = 0.8).
    With ``conserve_lumen`` the rest of the section widens to make up for
    it, a - beta sin^2(pi s / L) (1 - a / (c d / 2)) with beta such that the
    lumen area is constant: the crest still reaches c, the section's ends do
    not move."""

    name = "peristalsis"
    Params = PeristalsisParams

    @classmethod
    def validate(cls, scene):
        p = scene.mechanism.params
        if p.rise + p.fall >= 1:
            raise SceneError(f"mechanism.rise + mechanism.fall: {p.rise + p.fall:g} must be < 1")

    def __init__(self, scene, structure):
        n = len(structure.s_heart)
        super().__init__(scene, structure, np.arange(1, n - 1))
        p = scene.mechanism.params
        L = scene.structure.length
        self.w = p.width * L
        self.power = BUMPS[p.bump]
        self.s_start, self.s_end = 0.5 * self.w, L - 0.5 * self.w
        self.T = scene.period
        self.duration = self.T if p.wave == "coupled" else 1.0 / p.f_ref
        self.amp = 0.5 * scene.structure.contraction * scene.structure.diameter
        self.max_slope = self.amp * bump_slope(self.w, self.power)
        self.window = np.sin(np.pi * self.s / L) ** 2 if p.conserve_lumen else None
        # the widening moves the whole section, and its beams then need the passive walls'
        # step where they set it (512 x 320 and its 256 x 160 proxy: docs/studies/stability.md)
        self.moves_whole_wall = p.conserve_lumen

    def displacement(self, t, out):
        p = self.scene.mechanism.params
        out[...] = 0.0
        k_last = int(math.floor(t / self.T))
        k_first = int(math.floor((t - self.duration) / self.T)) + 1
        for k in range(max(k_first, 0), k_last + 1):  # waves still on the section
            A, prog = wave_amplitude(t - k * self.T, self.duration, p.rise, p.fall)
            sc = self.s_start + prog * (self.s_end - self.s_start)
            max_bump(self.s, sc, self.w, self.amp * A, self.power, out)
        if self.window is not None:
            conserve_area(out, self.window, self.amp)
