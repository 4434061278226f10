# Preset "paper": the reference settings of SPEC section 4 (600 x 600,
# ds = h/2, dt = 3.05e-5 s, 8 periods). Hours per run.
# PROVISIONAL: the performance study (issue 5) will confirm these and record
# the cost here.
grid.nx: 600
grid.ny: 600
structure.ds_factor: 0.5
time.dt: 3.05e-5
time.periods: 8
