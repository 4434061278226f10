# Preset "paper": the paper's resolution (600 x 600, ds = h/2, 8 periods).
# The paper's dt = 3.05e-5 s is above the stable limit of this engine's
# calibrated walls at 600^2 (docs/stability.md), so the step is `auto`:
# 1.2e-5 s for peristalsis (tethered heart), 6.0e-6 s for impedance and
# neuromechanical (passive walls, A_BEAM_PASSIVE).
# Cost measured on the 2-period 600^2 references (results/reference/): 40 min
# (peristalsis), 85 min (neuromechanical) and 85-105 min (impedance) on one
# core, so 8 periods take about 2.7 h, 5.7 h and 6-7 h per run.
grid.nx: 600
grid.ny: 600
structure.ds_factor: 0.5
time.dt: auto
time.periods: 8
