"""What an implicit treatment of the tethers alone would buy: the explicit step
law's terms (sweepib.core.timestep) per force family, for the `standard`
scenes of `make sweep-wo` at Wo = 1 on the preset's box at several grids.

The step with every term is `dt: auto`'s; without the tethers' term it is the
step the walls' springs and beams and the muscles allow (capped by the flow's
CFL cap), which is what the tethered points would allow if they were coupled
implicitly and everything else stayed explicit. Nothing is run.

    .venv/bin/python -m validation.implicit.bounds
"""
from __future__ import annotations

from sweepib.core.model import Model
from sweepib.core.timestep import effective_stiffness, stable_dt
from sweepib.study.planner import expand
from sweepib.study.sweepfile import load_sweep
from validation.lib.pages import ROOT

GRIDS = ((128, 80), (192, 120), (256, 160), (384, 240), (512, 320))


def without_tethers(scene) -> tuple[float, float]:
    """(dt: auto, the step the law allows without the tethers' term), s."""
    m = Model(scene)
    no_tethers = [f for f in m.forces if f.step_bound(m.step_law)[0] != "tether"]
    dt = scene.time.dt_safety * stable_dt(scene.fluid.rho, m.grid.h, effective_stiffness(no_tethers, m.step_law))
    return m.dt, min(dt, 0.05 * m.grid.h / scene.U)


def main() -> int:
    jobs = [j for j in expand(load_sweep(ROOT / "sweeps" / "wo.yaml", "standard")) if j.coords["wo"] == 1.0]
    print("| grid | " + " | ".join(j.coords["mechanism"] for j in jobs) + " |")
    print("|---" * (len(jobs) + 1) + "|")
    for nx, ny in GRIDS:
        cells = []
        for j in jobs:
            auto, free = without_tethers(j.scene.replace(**{"grid.nx": nx, "grid.ny": ny}))
            cells.append(f"{auto:.3g} → {free:.3g} s ({free / auto:.1f}x)")
        print(f"| {nx} x {ny} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
