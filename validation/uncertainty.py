"""Do the `converged` preset's error bands hold the finer runs kept here? (issue 44)

For every cell of `make sweep-wo PRESET=converged` whose runs are already kept
in results/bench/ (the same scene, FFT plans and outputs aside: the levels
128 x 80, 192 x 120 and 256 x 160, and for neuromechanical cells the coarsest
level's members), this forms the band the preset's gather forms
(sweepib.analysis.uncertainty: the three-level GCI and the members' prediction
half-width in quadrature) and sets it against the finest run of the same scene
kept on a finer grid (384 x 240 or 512 x 320, the same 4 periods), allowing
for that run's own error: it counts as inside when |u_ref - u| <= band +
|u_ref - u_next| (its difference from the next finer grid kept, 0 where there
is none).

Part ``timing`` runs the preset as a user does: `make sweep-wo
PRESET=converged` timed from a fresh clone of HEAD (validation.lib.fresh;
about 90 minutes on both cores: a timing, run it alone), its cube kept as
results/bench/converged-wo.nc with the times; the page then gives every cell's
band from that cube and names the cells whose band exceeds 5 % of
max(|u_mean|, 0.1 U). The page is docs/studies/uncertainty.md.

    .venv/bin/python -m validation.uncertainty [--jobs 2]      (make uncertainty; about 90 min, alone)
    .venv/bin/python -m validation.uncertainty --analyse-only
"""
from __future__ import annotations

import math
from pathlib import Path

import yaml

from sweepib import io
from sweepib.scene import scene_from_yaml
from sweepib.scene.presets import convergence
from sweepib.study.bands import cell_band
from sweepib.study.planner import expand
from sweepib.study.sweepfile import load_sweep
from validation.lib.fresh import timed_sweep
from validation.lib.pages import BENCH, DOCS, ROOT, fmt, opening, parts_parser, write_page

HEADLINE = ("The `converged` band holds the finer kept run in 11 of 11 cells where one is kept, but it is wide: "
            "on the 6 cells with all three levels kept (peristalsis and neuromechanical pumping at Wo 2, 4, 8) "
            "12-13 % of u_mean for peristalsis and 19-36 % for neuromechanical pumping, 1.1-8.5x the actual "
            "error; 5 of those 6 ladders are oscillatory, so no cell meets the 5 % aim.")
PAGE = DOCS / "uncertainty.md"
MARKER = "<!-- uncertainty-tables:end -->"
COMMAND = ".venv/bin/python -m validation.uncertainty --analyse-only"
CUBE = BENCH / "converged-wo.nc"      # `make sweep-wo PRESET=converged` from a fresh clone, with its times
# what does not change a run's u_mean: how FFTs are planned and threaded, what is written, the monitor
IGNORED = {"solver": ("fft_planner", "fft_threads"), "outputs": None, "monitor": None}


def _key(scene: dict) -> tuple[str, int]:
    """(the scene without its grid size and the keys that do not move u_mean, as text; nx)."""
    d = {k: dict(v) if isinstance(v, dict) else v for k, v in scene.items()}
    for section, keys in IGNORED.items():
        if keys is None:
            d.pop(section, None)
        else:
            for k in keys:
                d.get(section, {}).pop(k, None)
    nx = d["grid"].pop("nx")
    d["grid"].pop("ny")
    return yaml.safe_dump(d, sort_keys=True), int(nx)


def kept_runs(folder: Path = BENCH) -> dict:
    """(scene key, nx) -> [(u_mean, cube name)] of every ok cell of every kept cube."""
    runs: dict = {}
    for nc in sorted(Path(folder).glob("*.nc")):
        cube = io.read(nc)
        if "scene" not in cube or "u_mean" not in cube:
            continue
        for status, text, u in zip(cube.status.values.ravel(), cube.scene.values.ravel(),
                                   cube.u_mean.values.ravel()):
            if str(status) == "ok" and text:   # (rebuilt: keys added since take their defaults, the old behaviour)
                runs.setdefault(_key(scene_from_yaml(str(text)).to_dict()), []).append((float(u), nc.name))
    return runs


def cells(runs: dict) -> list[dict]:
    """Per cell of the converged Wo sweep: its kept levels, members and finer references."""
    jobs = expand(load_sweep(ROOT / "sweeps" / "wo.yaml", "converged"))
    out, coarsest = {}, min(j.scene.grid.nx for j in jobs)
    for job in jobs:
        key, nx = _key(job.scene.to_dict())
        cell = out.setdefault((job.coords["mechanism"], job.coords["wo"]),
                              {"mechanism": job.coords["mechanism"], "wo": job.coords["wo"], "levels": {},
                               "members": {}, "h": {}, "refs": {}})
        found = runs.get((key, nx))
        if job.coords["member"] == 0:
            cell["levels"][nx] = found[0][0] if found else math.nan
            cell["h"][nx] = job.scene.grid.h
            finer = sorted(n for (k, n) in runs if k == key and n > nx)
            cell["refs"].update({n: runs[(key, n)][0] for n in finer})
        if job.coords["level"] == coarsest:
            cell["members"][job.coords["member"]] = found[0][0] if found else math.nan
    return list(out.values())


def band(cell) -> dict:
    """The converged preset's band of a cell (as sweepib.study.bands forms it)."""
    nxs = sorted(cell["levels"])
    members = list(cell["members"].values()) if len(cell["members"]) > 1 else None
    g, w, total = cell_band([cell["h"][n] for n in nxs], [cell["levels"][n] for n in nxs], members,
                            convergence("converged").order)
    return {"u": g.value, "grid": g.error, "members": w, "total": total, "kind": g.kind}


def verdict(cell, b) -> dict | None:
    refs = {n: u for n, (u, _) in cell["refs"].items() if n > max(cell["levels"])}
    if not refs or not math.isfinite(b["total"]):
        return None
    finest = max(refs)
    u_ref, name = cell["refs"][finest]
    below = [n for n in refs if n < finest]
    own = abs(u_ref - refs[max(below)]) if below else 0.0
    actual = abs(u_ref - b["u"])
    return {"ref_nx": finest, "ref": u_ref, "cube": name, "own": own, "actual": actual,
            "inside": actual <= b["total"] + own, "ratio": b["total"] / actual if actual > 0 else math.inf}


def page(rows) -> str:
    lines = opening("Error bands of the `converged` preset against the finer runs kept", HEADLINE, COMMAND)
    lines += ["| mechanism | Wo | u/U at 128, 192, 256 | members at 128 (ε = 0, 1e-10, 2e-10) | ladder | "
              "u_mean ± band (relative) | grid part | members part | finer kept run | its own error | "
              "\\|ref − u\\| | inside | band / actual |", "|" + "---|" * 13]
    n_in = n = 0
    for cell, b, v in rows:
        levels = ", ".join(fmt(cell["levels"][k], "{:.3f}") for k in sorted(cell["levels"]))
        members = ", ".join(fmt(cell["members"][k], "{:.3f}") for k in sorted(cell["members"])) \
            if len(cell["members"]) > 1 else "–"
        rel = b["total"] / abs(b["u"]) if math.isfinite(b["total"]) and b["u"] else math.nan
        shown = f"{b['u']:.3f} ± {fmt(b['total'])} ({fmt(100 * rel, '{:.0f}')} %)" if math.isfinite(b["u"]) else "–"
        if v is None:
            tail = "– | – | – | – | –"
        else:
            n += 1
            n_in += v["inside"]
            tail = (f"{v['ref']:.3f} ({v['ref_nx']}, {v['cube']}) | {fmt(v['own'])} | {fmt(v['actual'])} | "
                    f"{'yes' if v['inside'] else 'no'} | {fmt(v['ratio'], '{:.1f}')}")
        lines.append(f"| {cell['mechanism']} | {cell['wo']:g} | {levels} | {members} | {b['kind']} | {shown} | "
                     f"{fmt(b['grid'])} | {fmt(b['members'])} | {tail} |")
    lines += ["", f"Inside: {n_in} of {n} cells with a finer run kept. A cell without all three levels kept "
                  "has no band here (–): the preset runs them; this page only reads what is kept.", ""]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    args = parts_parser(__doc__, ("timing",)).parse_args(argv)
    if not args.analyse_only:
        timed_sweep("sweep-wo", "converged", args.jobs, CUBE, "converged")
    rows = []
    for cell in cells(kept_runs()):
        b = band(cell)
        rows.append((cell, b, verdict(cell, b)))
    write_page(PAGE, page(rows), MARKER)
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
