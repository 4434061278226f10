"""The tethers alone coupled implicitly (docs/studies/implicit.md, "Tethers alone, run").

Every point held by a tether (the rigid loop, the pericardium, the driven
targets) has its tether force taken at the step's midpoint configuration and
solved for; the walls' springs and beams and the muscles stay explicit, taken
at the predictor. The scheme is the prototype's ``abcn`` step
(validation.implicit.implicit) with A = diag(k) on the tethered points only,
so the system is (I + dt/2 M_TT k) dX_T = r_T on those points, symmetric in
the k inner product and solved by CG there, unpreconditioned.

    .venv/bin/python -m validation.implicit.tethers MECH NX NY FRACTION [--periods P] [--atol_h A]

FRACTION is the step as a fraction of the one the explicit law allows without
the tethers' term (validation.implicit.bounds). The explicit coupling at its
`auto` step runs first in the same process, over the same periods: the
comparison and the wall times are side by side (one thread each). Records:
results/bench/implicit/tethers_*.json.
"""
from __future__ import annotations

import argparse

import numpy as np

from sweepib.core.forces import TargetForce
from sweepib.core.model import Model
from validation.implicit import implicit as im
from validation.implicit.bounds import free_dt
from validation.implicit.measure import compare, run, save, scene_for


class TetherModel(im.ImplicitModel):
    """The abcn step with only the tethers in the implicit solve, on the tethered points' unknowns."""

    def __init__(self, scene, dt, atol_h=1e-7, maxiter=2000):
        super().__init__(scene, dt=dt, rtol=0.0, maxiter=maxiter)
        targets = [f for f in self.forces if isinstance(f, TargetForce)]
        self.stiff = im.Stiffness(targets, self.structure.n)
        kt = np.zeros(self.structure.n)
        for f in targets:
            np.add.at(kt, f.idx, f.k)
        T = np.flatnonzero(kt > 0)
        self.Tv = np.column_stack([2 * T, 2 * T + 1]).ravel()
        self.kT = np.repeat(kt[T], 2)
        self.atol = atol_h * scene.grid.h * np.sqrt(2 * len(T))
        self._full = np.zeros(2 * self.structure.n)
        self._out = np.zeros((self.structure.n, 2))

    def _solve(self, r):
        def apply_A(v):
            return self.kT * v

        def apply_B(p, Ap):
            self._full[self.Tv] = Ap
            self.mob.apply(self._at_half, self._full.reshape(-1, 2), self._out)
            return p + self.theta * self.dt * self._out.ravel()[self.Tv]

        xT, it, _ = im.pcg_A(apply_B, apply_A, r[self.Tv], None, 0.0, self.atol, self.maxiter)
        self.iters.append(it)
        if it >= self.maxiter:
            raise FloatingPointError(f"tether solve: no convergence in {it} iterations")
        x = np.zeros_like(r)
        x[self.Tv] = xT
        return x


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mech")
    ap.add_argument("nx", type=int)
    ap.add_argument("ny", type=int)
    ap.add_argument("fraction", type=float)
    ap.add_argument("--periods", type=float, default=2.0)
    ap.add_argument("--atol_h", type=float, default=1e-7)
    a = ap.parse_args(argv)
    sc = scene_for(a.mech, a.nx, a.ny)
    auto, free = free_dt(sc)
    ref = run(Model(sc), a.periods)
    m = TetherModel(sc, a.fraction * free, a.atol_h)
    try:
        rec = run(m, a.periods)
    except FloatingPointError as e:
        rec = {"status": f"failed: {e}"}
    rec.update(auto_dt=auto, free_dt=free, factor=m.dt / auto, explicit=ref)
    save(f"tethers_{a.mech}_{a.nx}x{a.ny}_b{a.fraction:g}", rec)
    shown = ("status", "steps", "factor", "wall", "u_mean", "contraction", "tether_max", "lag_max")
    print(a.mech, a.nx, a.ny, a.fraction, {k: rec[k] for k in shown if k in rec}, rec.get("solver"),
          {k: ref[k] for k in shown if k in ref}, compare(rec, ref) if rec["status"] == "ok" else {}, flush=True)
    return 0 if rec["status"] == "ok" else 1


if __name__ == "__main__":
    raise SystemExit(main())
