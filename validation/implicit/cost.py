"""Cost of the implicit step's pieces in explicit-step units, side by side in one process (1 thread)."""
import sys, numpy as np
from validation.implicit.measure import scene_for, timed as tm
from validation.implicit.implicit import ImplicitModel
from sweepib.core.model import Model

for mech in sys.argv[1].split(","):
    for nx, ny in ((128, 80), (256, 160)):
        sc = scene_for(mech, nx, ny)
        e = Model(sc)
        for _ in range(50): e.step()
        m = ImplicitModel(sc, factor=20, rtol=1e-6)
        for _ in range(5): m.step()
        n = m.structure.n
        F = np.random.default_rng(0).standard_normal((n, 2)); out = np.empty((n, 2))
        N = 300 if nx == 128 else 100
        res = {}
        for rep in range(3):
            res.setdefault("explicit", []).append(tm(e.step, N))
            res.setdefault("mobility", []).append(tm(lambda: m.mob.apply(m._at_half, F, out), N))
            res.setdefault("A apply", []).append(tm(lambda: m._apply_A(F.ravel()), N))
            res.setdefault("cg vec ops", []).append(tm(lambda: (np.vdot(F, out), F + 0.3 * out, np.linalg.norm(F)), N))
            res.setdefault("implicit step (it=0 parts)", []).append(0)
        ex = np.median(res["explicit"])
        print(mech, nx, ny, "explicit step %.3f ms" % (ex * 1e3),
              " ".join("%s %.3f" % (k, np.median(v) / ex) for k, v in res.items() if k != "explicit"), flush=True)
