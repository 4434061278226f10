"""Shared pieces of the mechanisms: the bump profile and moving tethers."""
from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..forces import TargetForce


def bump(x, width):
    """Smooth bump of full width ``width``: (1 + cos(2 pi x / width)) / 2 on
    |x| <= width / 2, else 0. Same units as x."""
    x = np.asarray(x, float)
    return np.where(np.abs(x) <= 0.5 * width, 0.5 * (1 + np.cos(2 * np.pi * x / width)), 0.0)


class Mechanism:
    name = ""
    pericardium_default = False
    Params = None
    variables: dict = {}  # name -> (dims, units, long_name) of what record()/summary() return

    @classmethod
    def validate(cls, scene) -> None:
        """Cross-field checks; raise SceneError naming the field."""

    def __init__(self, scene, structure):
        self.scene, self.structure = scene, structure
        self.forces = []

    def update(self, t: float, X: np.ndarray) -> None:
        """Set targets / stiffnesses for time t (s)."""

    def coords(self) -> dict:
        """Extra dataset coordinates: name -> (dims, values, attrs)."""
        return {}

    def record(self, X: np.ndarray) -> dict:
        """Per-output-sample diagnostics at positions X (name -> array)."""
        return {}

    def attrs(self) -> dict:
        """Scalar facts for the dataset attributes."""
        return {}

    def summary(self) -> dict:
        """End-of-run diagnostics (name -> array or scalar)."""
        return {}


class WallTethers(Mechanism):
    """A mechanism that drives heart-wall points through moving tethers.

    Subclasses pick the stations (``self.stations``, indices into s_heart)
    and implement ``displacement(t) -> (n_stations,)`` m toward the centreline.
    """

    def __init__(self, scene, structure, stations):
        super().__init__(scene, structure)
        st = structure
        self.stations = np.asarray(stations)
        bottom, top = st.heart_bottom[self.stations], st.heart_top[self.stations]
        idx = np.concatenate([bottom, top])
        self.Y0 = st.X0[idx].copy()
        self.sign = np.concatenate([np.ones(len(bottom)), -np.ones(len(top))])
        k = self.params_k_drive()
        self.tether = TargetForce(idx, self.Y0, k)
        self.forces = [self.tether]
        self.s = st.s_heart[self.stations]

    def params_k_drive(self):
        k = getattr(self.scene.mechanism.params, "k_drive", None)
        return self.scene.structure.k_target if k is None else k

    def update(self, t, X):
        a = self.displacement(t)
        self.tether.Y[:, 1] = self.Y0[:, 1] + self.sign * np.concatenate([a, a])


def check_fraction(value, path):
    if not 0 < value < 1:
        raise SceneError(f"{path}: {value!r} is out of range; allowed (0, 1)")
