"""Diagnostics: what a run measures at each output sample (no physics state)."""
from __future__ import annotations

import numpy as np


def section_geometry(scene, which: str, n: int):
    """Sample points (n, 2) m across a rigid cross-section of the loop and the
    counterclockwise unit tangent (2,) there."""
    sp = scene.structure
    r1, r2, half = sp.r_outer, sp.r_outer - sp.diameter, 0.5 * sp.length
    across = r2 + (np.arange(n) + 0.5) / n * (r1 - r2)
    if which == "top":
        P = np.column_stack([np.zeros(n), across])
        tangent = np.array([-1.0, 0.0])
    elif which == "right":
        P = np.column_stack([half + across, np.zeros(n)])
        tangent = np.array([0.0, 1.0])
    elif which == "left":
        P = np.column_stack([-half - across, np.zeros(n)])
        tangent = np.array([0.0, -1.0])
    else:  # validated by the scene
        raise ValueError(which)
    return P, tangent


class Probe:
    """Measures one output sample from a Model.

    ``u_section``: section-averaged counterclockwise velocity / U.
    ``gap``: heart-wall gap / d at each heart station (the kymograph).
    ``tether``: max rigid-point drift from its target / d.
    """

    def __init__(self, scene, model):
        self.model, self.U, self.d = model, scene.U, scene.structure.diameter
        self.P, self.tangent = section_geometry(scene, scene.outputs.section,
                                                scene.outputs.section_points)
        self._UP = np.zeros_like(self.P)

    def u_section(self) -> float:
        m = self.model
        m.interpolate(self.P, m.fluid.u, self._UP)
        return float((self._UP @ self.tangent).mean() / self.U)

    def gap(self) -> np.ndarray:
        st, X = self.model.structure, self.model.X
        return np.linalg.norm(X[st.heart_top] - X[st.heart_bottom], axis=1) / self.d

    def tether(self) -> float:
        st, X = self.model.structure, self.model.X
        if not len(st.rigid):
            return 0.0
        return float(np.linalg.norm(X[st.rigid] - st.X0[st.rigid], axis=1).max() / self.d)


def pulse_means(t_over_T: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Mean of u over each complete period (time in units of T; samples at
    the end of each output interval, so period k holds t in (k, k+1])."""
    n = int(np.floor(t_over_T[-1] + 1e-9)) if len(t_over_T) else 0
    out = np.full(n, np.nan)
    for k in range(n):
        sel = (t_over_T > k + 1e-9) & (t_over_T <= k + 1 + 1e-9)
        if sel.any():
            out[k] = u[sel].mean()
    return out
