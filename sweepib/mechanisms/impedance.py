"""Impedance pumping: an off-centre pinch on a passive elastic section."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..scene.fields import choice, ranged
from . import register
from ..kernels.mechanisms import BUMPS, bump_slope, max_bump
from .base import WallTethers, fits_inside


@dataclass(frozen=True)
class ImpedanceParams:
    center: float = ranged(0.2, 0, 1, "pinch centre / L, from the inflow end (0) to the outflow end (1)",
                           lo_open=True, hi_open=True)
    width: float = ranged(0.1, 0, 1, "pinch width / L", lo_open=True)
    bump: str = choice("cosine", BUMPS, "the pinch's profile, as peristalsis' bump", since=2)
    k_drive: float | None = ranged(None, 0, math.inf, "tether stiffness of the pinch (null: k_target)", lo_open=True)


@register
class Impedance(WallTethers):
    """Pinch targets move toward the centreline by
    (c d / 2) (1 - cos 2 pi f t) / 2 g(s - s_p); the rest of the section is
    passive (springs and beams only)."""

    name = "impedance"
    Params = ImpedanceParams

    @classmethod
    def validate(cls, scene):
        p = scene.mechanism.params
        lo, hi, *_, why = cls.effective_ranges({"width": p.width})["center"]
        if not (lo < p.center < hi):
            raise SceneError(f"mechanism.center: {p.center:g} is out of range; allowed ({lo:g}, {hi:g}) ({why})")

    @classmethod
    def effective_ranges(cls, given):
        return fits_inside("center", "width", given, cls)

    def __init__(self, scene, structure):
        p = scene.mechanism.params
        L = scene.structure.length
        s = structure.s_heart
        self.w = p.width * L
        self.sp = p.center * L
        stations = np.flatnonzero(np.abs(s - self.sp) < 0.5 * self.w)
        super().__init__(scene, structure, stations)
        self.profile = np.zeros(len(self.s))
        max_bump(self.s, self.sp, self.w, 1.0, BUMPS[p.bump], self.profile)
        self.amp = 0.5 * scene.structure.contraction * scene.structure.diameter
        self.max_slope = self.amp * bump_slope(self.w, BUMPS[p.bump])   # its passive beams weigh more anyway
        self.f = scene.time.frequency

    def displacement(self, t, out):
        np.multiply(self.profile, self.amp * 0.5 * (1 - math.cos(2 * math.pi * self.f * t)), out=out)
