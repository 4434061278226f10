"""Side-by-side wall time, one process, one thread: explicit auto vs the implicit step (factors given), from a
state at t0 (both run there from rest), interleaved timed blocks. Prints per-step cost split into the
non-iterative part and per-iteration cost, in explicit-step units, and the wall time per period."""
import sys, time, numpy as np
from validation.implicit.measure import scene_for
from validation.implicit.implicit import ImplicitModel
from sweepib.core.model import Model

mech, nx, ny = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
factors = [float(f) for f in sys.argv[4].split(",")]
t0 = float(sys.argv[5]) if len(sys.argv) > 5 else 0.15
atol_h = float(sys.argv[6]) if len(sys.argv) > 6 else 1e-7
block = float(sys.argv[7]) if len(sys.argv) > 7 else 0.01      # timed block length, periods
pre_refresh = int(sys.argv[8]) if len(sys.argv) > 8 else 0       # > 0: SchurPrecond refreshed every that many steps
max_it = int(sys.argv[9]) if len(sys.argv) > 9 else 0           # > 0: also refreshed whenever the last solve took more iterations
from validation.implicit.implicit import SchurPrecond
sc = scene_for(mech, nx, ny)
T = sc.period
e = Model(sc)
while e.t < t0 * T: e.step()
ims = {}
for f in factors:
    m = ImplicitModel(sc, factor=f, rtol=0.0, maxiter=3000,
                      precond=(lambda mm: SchurPrecond(mm, refresh=pre_refresh, max_it=max_it)) if pre_refresh else None)
    m.atol = atol_h * sc.grid.h * np.sqrt(2 * m.structure.n)
    while m.t < t0 * T: m.step()
    ims[f] = m
res = {"explicit": []}
for rep in range(3):
    n = max(1, int(round(block * T / e.dt)))
    t = time.perf_counter()
    for _ in range(n): e.step()
    res["explicit"].append((time.perf_counter() - t) / n)
    for f, m in ims.items():
        n = max(1, int(round(block * T / m.dt)))
        it0, ts0 = sum(m.iters), m.t_solve
        tp0 = m.t_pre
        t = time.perf_counter()
        for _ in range(n): m.step()
        el = time.perf_counter() - t
        its = sum(m.iters) - it0
        tsolve = m.t_solve - ts0
        tpre = m.t_pre - tp0          # preconditioner refreshes (inside t_solve)
        res.setdefault(f, []).append((el / n, its / n, (el - tsolve) / n, (tsolve - tpre) / max(its, 1), tpre / n))
ex = np.median(res["explicit"])
print(f"{mech} {nx}x{ny} from t/T={t0} atol={atol_h:g} h: explicit step {ex*1e3:.3f} ms, dt {e.dt:.3g}, "
      f"{T/e.dt:.0f} steps/T, {T/e.dt*ex:.2f} s/T")
for f, m in ims.items():
    a = np.array(res[f])
    step, its, base, per_it, pre_t = np.median(a, axis=0)
    print(f"  implicit x{f:g}: dt {m.dt:.3g}, {T/m.dt:.0f} steps/T, iterations {its:.1f}/step, step {step/ex:.2f} explicit "
          f"steps = {base/ex:.2f} (non-iterative) + {its:.1f} x {per_it/ex:.3f} (per iteration) + {pre_t/ex:.2f} (refreshes); "
          f"{T/m.dt*step:.2f} s/T; wall-time ratio explicit/implicit {T/e.dt*ex/(T/m.dt*step):.2f}", flush=True)
