# Preset "paper": the paper's resolution (600 x 600, ds = h/2, 8 periods).
# The paper's dt = 3.05e-5 s is above the stable limit of this engine's
# calibrated walls at 600^2 (2.4e-5 s: k_target = 1e7, k_beam = 1e-17;
# docs/stability.md), so the step is `auto` (about 1.4e-5 s).
# Cost: about 0.56 M steps per run at 13 ms each on one core (about 2 h per
# run; docs/performance.md); not measured end to end here.
grid.nx: 600
grid.ny: 600
structure.ds_factor: 0.5
time.dt: auto
time.periods: 8
