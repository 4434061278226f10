"""Every job digest the shipped sweeps and scenes give, one per line, so two
trees can be compared by the identity of what they would run:

    python -m validation.digests > A.txt     # in one tree, then in the other
    diff A.txt B.txt                          # no output: the same digests

Lines: each sweep file of sweeps/ under each preset (``<file> <preset> <job
label> <digest>``), then each scene of sweeps/scenes/ and validation/scenes/
as shipped and with each of the version-2 keys in ``LATER`` set away from
its default (``<file> <key>=<value> <digest>``). The keys are listed here,
not read from the fields' ``since``, so the script runs on a tree from
before the digest was versioned too.
"""
from __future__ import annotations

import sys
from pathlib import Path

import sweepib
from sweepib.errors import SceneError
from sweepib.study.planner import expand

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ("quick", "standard", "paper", "converged")
LATER = (("structure.wall_offset", 0.5), ("grid.shift_y", 0.25), ("solver.delta_kernel", "three_point"),
         ("fluid.advection_form", "upwind3"))


def lines() -> list[str]:
    out = []
    for f in sorted((ROOT / "sweeps").glob("*.yaml")):
        for preset in PRESETS:
            try:
                out += [f"{f.name} {preset} {j.label()} {j.digest}" for j in expand(f, preset=preset)]
            except SceneError as exc:
                out.append(f"{f.name} {preset} refused: {str(exc).splitlines()[0][-80:]}")
    for f in sorted([*(ROOT / "sweeps" / "scenes").glob("*.yaml"), *(ROOT / "validation" / "scenes").glob("*.yaml")]):
        name = f.relative_to(ROOT)
        try:
            scene = sweepib.load_scene(f)
        except SceneError:
            continue   # (a base file, not a scene)
        out.append(f"{name} as-shipped {scene.digest()}")
        out += [f"{name} {k}={v} {scene.replace(**{k: v}).digest()}" for k, v in LATER]
    return out


def main() -> int:
    print("\n".join(lines()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
