"""`dt: auto` against the passive walls' slow instability, which 200-step
probes miss (docs/studies/stability_long.md): a long run past the time where
the step the law replaced diverged. Marked ``long``: `make check-long` runs
it beside test_stability_waves.py's, `make test` leaves it out."""
from pathlib import Path

import pytest

from sweepib.core.model import Model
from sweepib.core.timestep import stable_dt
from sweepib.run.simulation import Simulation
from sweepib.scene import load_scene

pytestmark = pytest.mark.long   # (make check-long; make test leaves them out)

SCENES = Path(__file__).resolve().parents[1] / "sweeps" / "scenes"


def _scene(name="peristalsis", **kw):
    base = {"grid.nx": 64, "grid.ny": 64, "solver.fft_planner": "FFTW_ESTIMATE", "outputs.boundary": False}
    return load_scene(SCENES / f"{name}.yaml", **{**base, **kw})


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
