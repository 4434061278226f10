"""What an implicit treatment of the linear forces would buy: the explicit step
law's terms (sweepib.core.timestep) per force family, for the scenes of `make
sweep-wo` at Wo = 1, on `standard`'s box at several grids and on `paper`'s.

The step with every term is `dt: auto`'s. Without the tethers' term it is the
step the walls' springs and beams and the muscles allow; without the tethers'
and the beams' terms, the step the springs and muscles allow. Tethers and
beams are the forces linear in the positions with a constant stiffness (the
beams bend about a fixed rest curvature), so those are the steps an implicit
solve of the tethers alone, or of both, would allow with the rest explicit
(capped by the flow's CFL cap). Nothing is run.

    .venv/bin/python -m validation.implicit.bounds
"""
from __future__ import annotations

from sweepib.core.model import Model
from sweepib.core.timestep import auto_dt_max, effective_stiffness
from sweepib.study.planner import expand
from sweepib.study.sweepfile import load_sweep
from validation.lib.pages import ROOT

GRIDS = (("standard", 128, 80), ("standard", 192, 120), ("standard", 256, 160), ("standard", 384, 240),
         ("standard", 512, 320), ("paper", 600, 600))


def free_dt(scene, implicit=("target",)) -> tuple[float, float]:
    """(dt: auto, the step the law allows without the terms of the forces named in ``implicit``), s."""
    m = Model(scene)
    explicit = [f for f in m.forces if f.name not in implicit]
    return m.dt, auto_dt_max(scene, effective_stiffness(explicit, m.step_law))


def main() -> int:
    rows = {}
    for preset, nx, ny in GRIDS:
        jobs = [j for j in expand(load_sweep(ROOT / "sweeps" / "wo.yaml", preset)) if j.coords["wo"] == 1.0]
        cells = []
        for j in jobs:
            sc = j.scene.replace(**{"grid.nx": nx, "grid.ny": ny})
            auto, tethers = free_dt(sc)
            _, linear = free_dt(sc, ("target", "beam"))
            cells.append(f"{auto:.3g}: {tethers / auto:.1f}x, {linear / auto:.1f}x")
        rows[f"{nx} x {ny} ({preset})"] = cells
    print("| grid | " + " | ".join(j.coords["mechanism"] for j in jobs) + " |")
    print("|---" * (len(jobs) + 1) + "|")
    for grid, cells in rows.items():
        print(f"| {grid} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
