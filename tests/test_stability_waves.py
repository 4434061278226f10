"""`dt: auto` against the instabilities of walls moved by the mechanism, which
200-step probes miss: the lumen-keeping wave and waves steeper than
STEEP_SLOPE (docs/studies/stability.md, docs/studies/stability_steep.md). Each
drives a run past the time where the step the law replaced diverged."""
from pathlib import Path

import pytest

from sweepib.core.model import Model
from sweepib.run.simulation import Simulation
from sweepib.scene import load_scene

pytestmark = pytest.mark.long   # (make check-long; make test leaves them out)

SCENES = Path(__file__).resolve().parents[1] / "sweeps" / "scenes"


def _scene(name="peristalsis", **kw):
    base = {"grid.nx": 64, "grid.ny": 64, "solver.fft_planner": "FFTW_ESTIMATE", "outputs.boundary": False}
    return load_scene(SCENES / f"{name}.yaml", **{**base, **kw})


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
