"""The stable-dt law behind ``dt: auto`` and divergence as a recorded result.

The law (``stability.stable_dt`` of ``stability.effective_stiffness``) is the
measured limit (docs/studies/stability.md, ``make bench-stability``). These tests pin
it from both sides at 64^2 for the three stiffness branches (tethers, wall
springs, wall beams): just below the law a run survives, well above it the
monitor stops the run within a few steps and the partial output is written.
"""
import math
from pathlib import Path

import numpy as np
import pytest

import sweepib
from sweepib import io
from sweepib.core.model import Model
from sweepib.scene import load_scene
from sweepib.core.timestep import StepLaw, choose_dt, effective_stiffness, stable_dt
from sweepib.run.simulation import Simulation

SCENES = Path(__file__).resolve().parents[1] / "sweeps" / "scenes"

STEPS = 400        # planned horizon of the fast runs, in steps at the largest dt
CAUGHT_WITHIN = 25  # steps; the benchmark measures <= 15 at 2x (tethers, springs, beams)

# tether-, spring- and beam-dominated walls (k_eff from the first, second, third term)
BRANCHES = {
    "tether": {},
    "spring": {"structure.k_spring": 0.056},
    "beam": {"structure.k_beam": 1e-10},
}


def _scene(name="peristalsis", **kw):
    base = {"grid.nx": 64, "grid.ny": 64, "solver.fft_planner": "FFTW_ESTIMATE", "outputs.boundary": False}
    return load_scene(SCENES / f"{name}.yaml", **{**base, **kw})


def _law(scene):
    """The law's dt (before dt_safety) for a scene."""
    model = Model(scene)
    return stable_dt(scene.fluid.rho, scene.grid.h, model.k_eff)


def _run(scene, dt, steps):
    sc = _scene(**_overrides(scene), **{"time.dt": dt, "time.periods": steps * dt / scene.period})
    return Simulation(sc).run()


def _overrides(scene):
    s = scene.structure
    return {"structure.k_spring": s.k_spring, "structure.k_beam": s.k_beam}


@pytest.mark.parametrize("branch", sorted(BRANCHES))
def test_law_brackets_the_limit(branch):
    """0.9 x law survives; 1.3 x law diverges (the law is within 30 % of the limit)."""
    sc = _scene(**BRANCHES[branch])
    law = _law(sc)
    ok = _run(sc, 0.9 * law, STEPS)
    assert ok.attrs["status"] == "ok", ok.attrs["reason"]
    bad = _run(sc, 1.3 * law, STEPS)
    assert bad.attrs["status"] == "diverged"
    assert bad.attrs["steps"] < STEPS


@pytest.mark.parametrize("branch", sorted(BRANCHES))
def test_twice_the_stable_dt_is_caught_within_a_few_steps(branch, tmp_path):
    sc = _scene(**BRANCHES[branch])
    law = _law(sc)
    horizon = STEPS * 2 * law / sc.period
    bad = _scene(**BRANCHES[branch], **{"time.dt": 2 * law, "time.periods": horizon})
    out = tmp_path / "bad.nc"
    ds = sweepib.simulate(bad, output=out)
    a = ds.attrs
    assert a["status"] == "diverged"
    assert a["reason"] and a["fail_where"] and np.isfinite(a["fail_time"])
    assert a["steps"] <= CAUGHT_WITHIN
    back = io.read(out)
    assert back.attrs["status"] == "diverged" and back.sizes["time"] >= 1
    assert np.isfinite(back.u_section.values).all()

    # dt: auto over the same physical horizon (more steps) stays ok
    auto = Simulation(_scene(**BRANCHES[branch], **{"time.periods": horizon})).run()
    assert auto.attrs["status"] == "ok", auto.attrs["reason"]
    assert auto.attrs["steps"] > STEPS
    assert auto.attrs["dt"] <= 0.6 * law * (1 + 1e-12)


@pytest.mark.parametrize("kw", [
    {},
    {"grid.nx": 96, "grid.ny": 96, "time.frequency": 2.2},
    {"time.frequency": 0.3, "outputs.samples_per_period": 7},
    {"structure.k_target": 3.24e8},
    {"structure.k_spring": 0.056},
    {"time.dt": 1.234e-4},
    {"time.dt": 0.2, "outputs.samples_per_period": 3},
])
def test_choose_dt_divides_the_output_interval_exactly(kw):
    sc = _scene(**kw)
    model = Model(sc)
    dt, n = choose_dt(sc, model.k_eff)
    sample = sc.period / sc.outputs.samples_per_period
    assert n >= 1 and isinstance(n, int)
    assert n * dt == pytest.approx(sample, rel=1e-14)
    cap = float(sc.time.dt) if sc.time.dt != "auto" else sc.time.dt_safety * _law(sc)
    assert dt <= cap * (1 + 1e-12)
    assert dt > cap * (1 - 1 / n) * (1 - 1e-12) or n == 1   # the largest such step


def test_effective_stiffness_uses_resolved_modes_not_the_zigzag():
    sc = _scene(**{"grid.nx": 256, "grid.ny": 256})
    m = Model(sc)
    # the default wall's zig-zag stiffness 16 k_beam / ds^4 exceeds k_target at 256^2 ...
    assert 16 * sc.structure.k_beam / m.structure.ds ** 4 > sc.structure.k_target
    # ... but its resolved modes do not, so the tethers set the step
    assert m.k_eff == pytest.approx(sc.structure.k_target)
    # each force states its own bound: the tethers' is the largest
    law = StepLaw(sc.grid.h, m.structure.ds, m.coupling.law_weights, m.forces[0].idx)
    bounds = {}
    for kind, k in (f.step_bound(law) for f in m.forces):
        bounds[kind] = max(k, bounds.get(kind, 0.0))
    assert bounds["tether"] == pytest.approx(sc.structure.k_target) and bounds["wall"] < bounds["tether"]
    assert effective_stiffness(m.forces, law) == m.k_eff
    assert stable_dt(1025.0, 1e-6, 0.0) == math.inf


def test_effective_stiffness_adds_muscles_to_tethers():
    from sweepib.core.timestep import A_MUSCLE
    sc = _scene("neuromechanical", **{"mechanism.k_muscle": 1e8})
    k = Model(sc).k_eff
    assert k == pytest.approx(sc.structure.k_target + A_MUSCLE * 1e8)


@pytest.mark.parametrize("kernel", ["cosine", "three_point"])
def test_passive_walls_get_the_long_run_beam_law(kernel):
    """Untethered beam points take A_BEAM_PASSIVE; fully tethered walls keep A_BEAM, under either kernel
    (the 3-point kernel's beam weight on both: with the tethers' weight on passive beams, impedance
    diverged at t/T = 0.39 on 384 x 240 at every Wo tried, docs/studies/placement.md)."""
    from sweepib.core.timestep import A_BEAM, A_BEAM_PASSIVE
    over = {"grid.nx": 128, "grid.ny": 128, "structure.k_beam": 1e-17 * 4 ** 4,   # beam-limited
            "solver.coupling": "delta", "solver.delta_kernel": kernel}
    k = {name: Model(_scene(name, **over)).k_eff for name in ("peristalsis", "impedance", "neuromechanical")}
    assert k["impedance"] == pytest.approx(k["peristalsis"] * A_BEAM_PASSIVE / A_BEAM)
    assert k["neuromechanical"] == pytest.approx(k["impedance"], rel=1e-3)   # + its small muscle term


def test_divergence_free_beams_get_their_own_weight_and_auto_holds_at_384():
    """Under the divergence-free coupling beams weigh A_BEAM_DF. At 384^2,
    where that sets the step, 200 steps from rest at `dt: auto` stay
    bounded, while the delta coupling's auto step, run with this coupling,
    blows up within them (the limit the weight was measured from)."""
    from sweepib.core.timestep import A_BEAM, A_BEAM_DF
    from sweepib.run.monitor import Monitor

    over = {"grid.nx": 128, "grid.ny": 128, "structure.k_beam": 1e-17 * 4 ** 4}   # beam-limited
    k = {c: Model(_scene(**over, **{"solver.coupling": c})).k_eff for c in ("delta", "divergence_free")}
    assert k["divergence_free"] == pytest.approx(k["delta"] * A_BEAM_DF / A_BEAM)

    kw = {"grid.nx": 384, "grid.ny": 384, "solver.coupling": "divergence_free"}
    dt_delta = Model(_scene(**{**kw, "solver.coupling": "delta"})).dt
    failures = {}
    for label, extra in (("auto", {}), ("delta's step", {"time.dt": dt_delta})):
        m = Model(_scene(**kw, **extra))
        mon = Monitor(m.scene.monitor, m.scene.structure.diameter, m)
        for i in range(200):
            m.step()
            if mon.check() is not None:
                failures[label] = i + 1
                break
    assert "auto" not in failures and Model(_scene(**kw)).dt < 0.6 * dt_delta
    assert failures.get("delta's step", 999) < 200


def test_divergence_free_springs_get_their_own_weight_and_auto_holds_on_the_ciona_heart():
    """Where muscles move a stiffly sprung wall under the divergence-free coupling, its springs set the
    step (docs/studies/muscle_limit.md: limit 9.45e-5 s on the Ciona heart at 256^2). `dt: auto` weighs
    them SPRING_DF and holds over the snap shut (0.0045 T); the step of spring weight 1 (the delta
    coupling's auto step, 1.09e-4 s) blows up during it."""
    from sweepib.core.timestep import SPRING_DF
    from sweepib.run.monitor import Monitor

    # the C code's tethers, where the map was measured (the scene's are 10x stiffer; its step is the same)
    ciona = lambda **kw: load_scene(SCENES / "ciona.yaml", **{"solver.fft_planner": "FFTW_ESTIMATE",
                                                               "structure.k_target": 4.108e6, **kw})
    soft = {"structure.k_spring": 0.3526 * 1e-3, "grid.nx": 128, "grid.ny": 128}   # springs far below the tethers
    k = {c: Model(ciona(**{"solver.coupling": c})).k_eff for c in ("delta", "divergence_free")}
    assert k["divergence_free"] == pytest.approx(k["delta"] * SPRING_DF)   # spring-bound at 256^2
    assert Model(ciona(**soft)).k_eff == Model(ciona(**soft, **{"solver.coupling": "delta"})).k_eff

    dt_delta = Model(ciona(**{"solver.coupling": "delta"})).dt
    failures = {}
    for label, extra in (("auto", {}), ("delta's step", {"time.dt": dt_delta})):
        m = Model(ciona(**extra))
        mon = Monitor(m.scene.monitor, m.scene.structure.diameter, m)
        while m.t < 0.01 * m.scene.period:
            m.step()
            if mon.check() is not None:
                failures[label] = m.t / m.scene.period
                break
    assert "auto" not in failures and Model(ciona()).dt < 0.6 * 9.45e-5 * 1.01
    assert failures.get("delta's step", 1.0) < 0.01
    assert Model(ciona()).dt == Model(load_scene(SCENES / "ciona.yaml")).dt   # the shipped tethers: the same step


# ---------------------------------------------------------------------------
# long-horizon runs: `dt: auto` outlasts instabilities that 200-step probes miss
# (docs/studies/stability_long.md, docs/studies/stability.md,
# docs/studies/stability_steep.md), each past the time where the step the law
# replaced diverged; marked ``long``: `make check-long` spreads them over the
# workers one by one, `make test` leaves them out
# ---------------------------------------------------------------------------

@pytest.mark.long   # (make check-long; make test leaves it out)
def test_auto_outlasts_the_slow_passive_wall_instability():
    """The instability the short probes miss (docs/studies/stability_long.md): at
    256^2 with k_beam x 16 (the beam term of 512^2 with the default walls)
    impedance's passive section diverges near t/T = 0.34 at 0.6 x the
    tethered-wall law, and lasts past it with `dt: auto`."""
    from sweepib.core.timestep import A_BEAM, A_BEAM_PASSIVE
    sc = _scene("impedance", **{"grid.nx": 256, "grid.ny": 256, "structure.k_beam": 1.6e-16,
                                "time.periods": 0.4})
    model = Model(sc)
    old = 0.6 * stable_dt(sc.fluid.rho, sc.grid.h, model.k_eff * A_BEAM / A_BEAM_PASSIVE)
    bad = Simulation(sc.replace(**{"time.dt": old})).run()
    assert bad.attrs["status"] == "diverged"
    assert 0.25 < bad.attrs["fail_time"] < 0.4
    assert model.dt < 0.6 * old       # auto is below the step that failed ...
    ok = Simulation(sc).run()
    assert ok.attrs["status"] == "ok", ok.attrs["reason"]   # ... and outlasts the failure


@pytest.mark.long   # (make check-long; make test leaves it out)
def test_auto_outlasts_the_instability_of_the_lumen_keeping_wave():
    """The lumen-keeping wave moves the whole heart section, and its beams
    need the passive walls' step: at 256 x 160 with k_beam x 16 (the beam
    term of 512 x 320, where `dt: auto` diverged at 0.24 T) it diverges
    near t/T = 0.44 at 0.6 x the tethered-wall law, where the SPEC wave
    holds, and lasts past it with `dt: auto`."""
    from sweepib.core.timestep import A_BEAM, A_BEAM_PASSIVE
    kw = {"grid.nx": 256, "grid.ny": 160, "grid.ly": 3.125e-4, "fluid.wo": 16.0, "structure.k_beam": 1.6e-16,
          "time.periods": 0.5}
    spec = Model(_scene(**kw))
    sc = _scene(**kw, **{"mechanism.conserve_lumen": True})
    model = Model(sc)
    assert model.k_eff == pytest.approx(spec.k_eff * A_BEAM_PASSIVE / A_BEAM)   # beams set the step ...
    bad = Simulation(sc.replace(**{"time.dt": spec.dt})).run()                  # ... the SPEC wave's step
    assert bad.attrs["status"] == "diverged"
    assert 0.3 < bad.attrs["fail_time"] < 0.5
    assert model.dt < 0.6 * spec.dt
    ok = Simulation(sc).run()
    assert ok.attrs["status"] == "ok", ok.attrs["reason"]


@pytest.mark.long   # (make check-long; make test leaves it out)
def test_auto_outlasts_the_steep_waves_instability():
    """Tethered walls driven steeper than STEEP_SLOPE (a bump of 0.15 L, slope
    1.17) diverge near the end of the wave's rise at the tethered walls'
    step on 384 x 240 at Wo = 8 (docs/studies/stability_steep.md: the SPEC wave,
    slope 0.88, holds there), and last past the rise with `dt: auto`, whose
    beams then weigh as on passive walls; the SPEC wave's step is unchanged,
    and so is the step where tethers set it (256 x 160)."""
    from sweepib.core.timestep import A_BEAM, A_BEAM_PASSIVE, STEEP_SLOPE
    from validation import stability_steep as steep

    spec, sc = steep.scene(384, {}), steep.scene(384, {"mechanism.width": 0.15})
    m_spec, m = Model(spec), Model(sc)
    assert m_spec.mechanism.max_slope < STEEP_SLOPE < m.mechanism.max_slope
    assert m.k_eff == pytest.approx(m_spec.k_eff * A_BEAM_PASSIVE / A_BEAM)   # the beams set both steps
    assert Model(steep.scene(256, {"mechanism.width": 0.15})).dt == Model(steep.scene(256, {})).dt
    bad = Simulation(sc.replace(**{"time.dt": m_spec.dt})).run()
    assert bad.attrs["status"] == "diverged" and 0.06 < bad.attrs["fail_time"] < 0.1
    ok = Simulation(sc).run()
    assert ok.attrs["status"] == "ok", ok.attrs["reason"]
