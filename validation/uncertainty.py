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
about 50 minutes on both cores: a timing, run it alone), its cube kept as
results/bench/converged-wo.nc with the times; the page then gives every cell's
band from that cube and names the cells whose band exceeds 5 % of
max(|u_mean|, 0.1 U). The page is docs/studies/uncertainty.md.

    .venv/bin/python -m validation.uncertainty [--jobs 2]      (make uncertainty; about 50 min, alone)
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
from validation.lib.runs import SMALL_FLOW

HEADLINE = ("`make sweep-wo PRESET=converged` takes 49 min on 2 cores from a fresh clone (85 runs, 8.5x "
            "`standard` on the same machine), within the 60-minute aim, and its band holds the finer kept run in "
            "10 of 11 cells (91 %); but only 5 of 21 cells have a band within 5 % (peristalsis at Wo 0.3, "
            "impedance at Wo <= 2): 14 of the 21 three-level ladders are oscillatory, so the band is their range, "
            "6-26 % of u_mean for peristalsis at Wo >= 1 and 11-24 % for neuromechanical pumping at Wo <= 8.")
PAGE = DOCS / "uncertainty.md"
MARKER = "<!-- uncertainty-tables:end -->"
COMMAND = ".venv/bin/python -m validation.uncertainty --analyse-only"
CUBE = BENCH / "converged-wo.nc"      # `make sweep-wo PRESET=converged` from a fresh clone, with its times
AIM = 0.05                            # the issue's aim: every band within 5 % of max(|u_mean|, 0.1 U)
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
        if nc == CUBE:      # the preset's own sweep: its cells are the bands checked, not references
            continue
        cube = io.read(nc)
        if "scene" not in cube or "u_mean" not in cube:
            continue
        for status, text, u in zip(cube.status.values.ravel(), cube.scene.values.ravel(),
                                   cube.u_mean.values.ravel()):
            if str(status) == "ok" and text:   # (rebuilt: keys added since take their defaults, the old behaviour)
                runs.setdefault(_key(scene_from_yaml(str(text)).to_dict()), []).append((float(u), nc.name))
    return runs


def cells(runs: dict, cube=None) -> list[dict]:
    """Per cell of the converged Wo sweep: its levels, members and finer references; the levels and
    members from ``cube`` (the preset's own sweep, :data:`CUBE`) where given, else from the kept runs."""
    jobs = expand(load_sweep(ROOT / "sweeps" / "wo.yaml", "converged"))
    out, coarsest = {}, min(j.scene.grid.nx for j in jobs)
    for job in jobs:
        key, nx = _key(job.scene.to_dict())
        mech, wo, member = job.coords["mechanism"], job.coords["wo"], job.coords["member"]
        if (mech, wo) not in out:
            out[(mech, wo)] = {"mechanism": mech, "wo": wo, "levels": {}, "members": {}, "h": {}, "refs": {}}
            if cube is not None and "member" in cube.dims:   # every member the sweep ran, the adaptive rounds' too
                at = cube.sel(mechanism=mech, wo=wo)
                out[(mech, wo)]["members"] = {float(m): float(v) for m, v in
                                              zip(at.member.values, at.u_mean_member.values) if math.isfinite(v)}
        cell = out[(mech, wo)]
        if cube is None:
            found = runs.get((key, nx))
            u = found[0][0] if found else math.nan
            if job.coords["level"] == coarsest:
                cell["members"][member] = u
        elif member == 0:
            level = cube.sel(mechanism=mech, wo=wo, level=job.coords["level"])
            u = float(level.u_mean_level) if str(level.status_level.values) == "ok" else math.nan
        if member == 0:
            cell["levels"][nx] = u
            cell["h"][nx] = job.scene.grid.h
            finer = sorted(n for (k, n) in runs if k == key and n > nx)
            cell["refs"].update({n: runs[(key, n)][0] for n in finer})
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


def relative(b) -> float:
    """The band against the aim's scale, max(|u_mean|, 0.1 U)."""
    return b["total"] / max(abs(b["u"]), SMALL_FLOW)


def timing(cube) -> list[str]:
    """The sweep's cost, from the times its fresh-clone run kept on the cube."""
    a = cube.attrs
    wall, cpu, ok = a["converged_sweep_wall_s"], a["converged_sweep_cpu_s"], int((cube.status == "ok").sum())
    runs = int((cube.status_level == "ok").sum() + (cube.members_used - (cube.members_used > 0)).sum())
    return ["## Cost", "",
            f"`make sweep-wo PRESET=converged` at commit {a['converged_commit'][:7]} in a fresh clone, "
            f"{a['converged_jobs']} jobs at a time, load average {a['converged_load_before']} before it "
            f"({a['converged_started']}):", "",
            "| step | wall | CPU | runs | within 60 min |", "|---|---|---|---|---|",
            f"| `make venv` | {a['converged_venv_wall_s'] / 60:.1f} min | – | – | – |",
            f"| `make sweep-wo PRESET=converged` ({ok} of {cube.status.size} cells ok) | {wall / 60:.1f} min | "
            f"{cpu / 60:.1f} min | {runs} | {'yes' if wall <= 60 * 60 else 'no'} |", ""]


def page(rows, cube=None) -> str:
    lines = opening("Error bands of the `converged` preset against the finer runs kept", HEADLINE, COMMAND)
    if cube is not None:
        lines += timing(cube) + ["## Bands", "",
                                 "Every cell of that sweep, its levels and members as it ran them "
                                 f"(`{CUBE.relative_to(ROOT)}`).", ""]
    lines += ["| mechanism | Wo | u/U at 128, 192, 256 | members at 128 (ε = 0, 1e-10, …) | ladder | "
              "u_mean ± band | band / max(\\|u\\|, 0.1 U) | within 5 % | grid part | members part | finer kept run | "
              "its own error | \\|ref − u\\| | inside | band / actual |", "|" + "---|" * 15]
    n_in = n = n_ok = n_band = 0
    for cell, b, v in rows:
        levels = ", ".join(fmt(cell["levels"][k], "{:.3f}") for k in sorted(cell["levels"]))
        members = ", ".join(fmt(cell["members"][k], "{:.3f}") for k in sorted(cell["members"])) \
            if len(cell["members"]) > 1 else "–"
        rel = relative(b) if math.isfinite(b["total"]) else math.nan
        n_band += math.isfinite(rel)
        n_ok += bool(rel <= AIM)
        within = "–" if not math.isfinite(rel) else ("yes" if rel <= AIM else "no")
        shown = f"{b['u']:.3f} ± {fmt(b['total'])}" if math.isfinite(b["u"]) else "–"
        if v is None:
            tail = "– | – | – | – | –"
        else:
            n += 1
            n_in += v["inside"]
            tail = (f"{v['ref']:.3f} ({v['ref_nx']}, {v['cube']}) | {fmt(v['own'])} | {fmt(v['actual'])} | "
                    f"{'yes' if v['inside'] else 'no'} | {fmt(v['ratio'], '{:.1f}')}")
        lines.append(f"| {cell['mechanism']} | {cell['wo']:g} | {levels} | {members} | {b['kind']} | {shown} | "
                     f"{fmt(100 * rel, '{:.1f} %')} | {within} | {fmt(b['grid'])} | {fmt(b['members'])} | {tail} |")
    lines += ["", f"Inside: {n_in} of {n} cells with a finer run kept. Within 5 %: {n_ok} of {n_band} cells "
                  "with a band."]
    if cube is None:
        lines += ["A cell without all three levels kept has no band here (–): the preset runs them; this "
                  "table only reads what is kept."]
    return "\n".join(lines + [""]) + "\n"


def main(argv=None) -> int:
    args = parts_parser(__doc__, ("timing",)).parse_args(argv)
    if not args.analyse_only and "timing" in args.parts:
        timed_sweep("sweep-wo", "converged", args.jobs, CUBE, "converged")
    cube = io.read(CUBE) if CUBE.exists() else None
    rows = []
    for cell in cells(kept_runs(), cube):
        b = band(cell)
        rows.append((cell, b, verdict(cell, b)))
    write_page(PAGE, page(rows, cube), MARKER)
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
