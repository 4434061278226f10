"""The paper's three signatures as verdicts (holds / does not hold / not
measurable), each with the number behind it, per mechanism and Wo: a
nonlinear frequency–flow relation, peak flow exceeding the wave speed, and a
bidirectional contraction wave. Every number is the run's own summary
(:mod:`sweepib.analysis.summary`), so the columns share one front measurement."""
from __future__ import annotations

import numpy as np

from ...analysis.fronts import no_front_reason, peristaltic_wave_speed
from .fmt import NA, finite, g, nanmax, nanmean, pm, value_range

HOLDS, FAILS, UNKNOWN = "holds", "does not hold", "not measurable"
#: u_mean(f) counts as nonlinear when the best straight line u = a + b f
#: misses it by more than this RMS fraction of u_mean (the 5 % the presets'
#: u_mean error budgets aim at).
NONLINEAR_RESIDUAL = 0.05

WAVE_METHOD = (
    "Wave speed: the faster contraction front fitted on the wall kymograph (each station's front is the "
    "first rise of 1 − gap/d through half its own peak; fronts at neighbouring stations are linked into one "
    "front; speed from a least-squares line over the middle 80 % of the front's way; a front must travel "
    "0.15 L from where it starts, on more than half of the complete beats). The same measurement gives the "
    "bidirectional column. Peak-to-wave, the paper's claim: the peak axial fluid speed on the heart "
    "centreline (`u_centre_peak`, largest over complete periods) × U over the wave speed; beside it the "
    "section-mean version (peak of the section-averaged u/U in the rigid tube × U over the wave speed).")


def _why_missing(c) -> str:
    """Why a cell has no signatures: the job's status or a short run ('' if neither)."""
    status = str(c.status.values)
    if status != "ok":
        return f"job {status}"
    if not np.isfinite(np.asarray(c.u_pulse.values, dtype=float)).any():
        return "run shorter than one period"
    return ""


def _scene(c):
    from ...scene import scene_from_yaml
    text = str(c.scene.values) if "scene" in c else ""
    return scene_from_yaml(text) if text else None


def prescribed_wave_speed(scene) -> float:
    """The peristaltic wave's exact speed (m/s) from its scene; NaN for other mechanisms."""
    if scene is None or scene.mechanism.name != "peristalsis":
        return float("nan")
    p, L = scene.mechanism.params, scene.structure.length
    duration = scene.period if p.wave == "coupled" else 1.0 / p.f_ref
    return peristaltic_wave_speed(L, p.width * L, duration, p.rise, p.fall)


def no_front(c) -> str:
    """Why the cell has no wave speed."""
    code = c.wave_reason.values if "wave_reason" in c else np.nan
    if not finite(code):
        return "no reason stored (gather with `--resummarize` to recompute the summaries)"
    return no_front_reason(code)


def wave_speed(c) -> str:
    """The measured wave speed, its fronts and (peristalsis) the exact speed, or why there is none."""
    why = _why_missing(c)
    if why:
        return f"{UNKNOWN}: {why}"
    v = float(c.wave_speed)
    if not finite(v):
        return f"{NA}: {no_front(c)}"
    text = f"{g(v * 1e3, 4)} mm/s from s/L = {g(c.wave_origin.values, 2)}"
    exact = prescribed_wave_speed(_scene(c))
    if finite(exact):
        text += f" (prescribed {g(exact * 1e3, 4)} mm/s: {100 * (v / exact - 1):+.2f} %)"
    return text


def peak_to_wave(c) -> tuple[str, str]:
    """(verdict, text) of "peak flow exceeds the wave speed"."""
    why = _why_missing(c)
    if why:
        return UNKNOWN, f"{UNKNOWN}: {why}"
    ratio = float(c.peak_to_wave)
    section = float(c.peak_to_wave_section) if "peak_to_wave_section" in c else np.nan
    peak = nanmax(c.u_centre_peak.values)
    if not finite(c.wave_speed):
        return UNKNOWN, f"{UNKNOWN}: no wave speed (why: the wave column); peak fluid speed {g(peak)} U"
    if not finite(ratio):
        return UNKNOWN, f"{UNKNOWN}: no peak fluid speed stored (gather with `--resummarize`)"
    verdict = HOLDS if ratio > 1 else FAILS
    return verdict, (f"{verdict}: {g(ratio)} (peak fluid speed {g(peak)} U); "
                     f"section-mean {g(section)}")


def bidirectional(c) -> tuple[str, str]:
    """(verdict, text) of "the contraction wave is bidirectional"."""
    why = _why_missing(c)
    if why:
        return UNKNOWN, f"{UNKNOWN}: {why}"
    if not finite(c.wave_speed):
        return UNKNOWN, f"{UNKNOWN}: no front (why: the wave column)"
    left, right = float(c.wave_speed_inflow), float(c.wave_speed_outflow)
    fronts = [f"{name} {g(v * 1e3)} mm/s" for name, v in (("inflow", left), ("outflow", right)) if finite(v)]
    verdict = HOLDS if float(c.bidirectional) > 0.5 else FAILS
    where = f"s/L = {g(c.wave_origin.values, 2)}"
    return verdict, f"{verdict}: fronts from {where}: " + ", ".join(fronts)


def backflow(c) -> str:
    why = _why_missing(c)
    frac, vol = nanmean(c.backflow_fraction.values), nanmean(c.backflow_volume.values)
    if why or not finite(frac):
        return f"{NA}: {why or 'no complete period'}"
    return (f"u < 0 for {100 * frac:.3g} % of each period; reversed / forward volume {g(vol, 2)}; "
            f"min u/U {g(np.nanmin(np.asarray(c.u_min.values, dtype=float)))}")


def nonlinear(mech: str, study) -> tuple[str, str]:
    """(verdict, text) of "flow against frequency is nonlinear", per conduction mode."""
    fq, swept = study.fq_cube, study.fq_mechanisms
    if fq is None:
        return UNKNOWN, f"{UNKNOWN}: not swept (no frequency sweep)"
    if mech not in swept:
        return UNKNOWN, f"{UNKNOWN}: not swept (the frequency sweep runs {', '.join(sorted(swept))})"
    if "nonlinearity" not in fq:
        return UNKNOWN, f"{UNKNOWN}: the frequency cube has no nonlinearity (re-gather it)"
    dim = fq.attrs.get("nonlinearity_dim", "frequency")
    if "mechanism" in fq.nonlinearity.dims:
        fq = fq.sel(mechanism=mech)
    from .fmt import combos
    verdicts, parts = [], []
    for sel in combos(fq, [d for d in fq.nonlinearity.dims if d != "fit"]):
        r = fq.nonlinearity.sel(sel)
        r1 = float(r.sel(fit="affine"))
        u = fq.u_mean.where(fq.status == "ok").sel(sel).values.astype(float)
        n = int(np.isfinite(u).sum())
        label = ", ".join(str(v) for v in sel.values())
        if n < 3 or not finite(r1):
            verdicts.append(UNKNOWN)
            parts.append((label, f"{n} {dim} values ok, 3 needed"))
            continue
        verdicts.append(HOLDS if r1 > NONLINEAR_RESIDUAL else FAILS)
        positive = "yes" if (u[np.isfinite(u)] > 0).all() else "no"
        parts.append((label, f"r₁ = {g(r1, 2)}, r₀ = {g(r.sel(fit='origin'), 2)} ({n} {dim} values; "
                             f"u_mean > 0 at all: {positive})"))
    verdict = verdicts[0] if len(set(verdicts)) == 1 else "mixed"
    text = "; ".join((f"{label}: " if label else "") + (f"{v}, " if verdict == "mixed" else "") + part
                     for v, (label, part) in zip(verdicts, parts))
    return verdict, f"{verdict}: {text}"


def over_wo(rows: list, label: str) -> str:
    """One claim's verdicts over Wo, ``rows`` = [(wo, verdict, number)], as one
    cell: the Wo of each verdict and the range of its ``label``-ed numbers."""
    out = []
    for verdict in (HOLDS, FAILS, UNKNOWN):
        wos = [w for w, v, _ in rows if v == verdict]
        if wos:
            nums = [x for w, v, x in rows if v == verdict]
            span = value_range(nums)
            out.append(f"{verdict} at Wo {', '.join(g(w) for w in wos)} ({len(wos)} of {len(rows)})"
                       + (f", {label} {span}" if span != NA else ""))
    return "; ".join(out)


def other_hearts(study):
    """(label, Wo, cube cell) of each run of the report's other hearts (none without that sweep)."""
    from ...scene import scene_from_yaml
    cube = study.hearts_cube
    if cube is None:
        return []
    out = []
    for label in cube.mechanism.values.tolist():
        c = cube.sel(mechanism=label)
        text = str(c.scene.values) if "scene" in c else ""
        out.append((label, scene_from_yaml(text).wo if text else float("nan"), c))
    return out


def signature_tables(page, study) -> None:
    """The claims per mechanism (over Wo), then per mechanism and Wo."""
    cube, other, w1 = study.wo_cube, study.other, study.w1
    summary, detail = [], []
    for mech in study.mechanisms:
        ptw, bid = [], []
        for wo in cube.wo.values.tolist():
            c = cube.sel(mechanism=mech, wo=wo, **other)
            (pv, pt), (bv, bt) = peak_to_wave(c), bidirectional(c)
            ptw.append((wo, pv, float(c.peak_to_wave) if pv != UNKNOWN else np.nan))
            bid.append((wo, bv, float(c.wave_origin) if bv != UNKNOWN else np.nan))
            u = pm(c) if str(c.status.values) == "ok" else f"{NA}: job {c.status.values}"
            detail.append([mech, g(wo), u, wave_speed(c), pt, bt, backflow(c)])
        c1 = cube.sel(mechanism=mech, wo=w1, **other)
        summary.append([mech, pm(c1) if str(c1.status.values) == "ok" else f"job {c1.status.values}",
                        nonlinear(mech, study)[1], over_wo(ptw, "ratio"), over_wo(bid, "fronts from s/L ="),
                        backflow(c1)])
    for label, wo, c in other_hearts(study):
        (pv, pt), (bv, bt) = peak_to_wave(c), bidirectional(c)
        u = pm(c) if str(c.status.values) == "ok" else f"{NA}: job {c.status.values}"
        summary.append([f"{label} (other heart, Wo = {g(wo, 2)})", u, f"{UNKNOWN}: not swept (one run)",
                        pt, bt, backflow(c)])
        detail.append([label, g(wo, 2), u, wave_speed(c), pt, bt, backflow(c)])
    page.h(2, "Signatures per mechanism")
    page.table(["mechanism", f"mean flow u/U (Wo = {w1:g})", "nonlinear frequency–flow relation",
                "peak flow exceeds the wave speed (peak-to-wave ratio)", "bidirectional contraction wave",
                f"back-flow between beats (Wo = {w1:g})"], summary, caption=(
        "Each of the paper's claims as a verdict over the swept Wo: holds, does not hold, or not measurable "
        "(the reason per Wo is in the next table). Nonlinear: the affine fit u = a + b f of u_mean against "
        f"frequency misses it by r₁ > {NONLINEAR_RESIDUAL:g} (RMS residual / RMS u_mean; r₀: the fit "
        "through the origin), per conduction mode (mixed: the modes differ). Other hearts (sweepib report "
        "--hearts) are one run each on their own grid, at their own Wo. " + WAVE_METHOD))
    page.h(2, "Signatures per mechanism and Womersley number")
    page.table(["mechanism", "Wo", "u_mean (u/U)", "contraction wave speed", "peak flow exceeds the wave speed",
                "bidirectional contraction wave", "back-flow between beats"], detail,
               caption="One row per run of the Womersley sweep; the measurements are those of the table above.")
