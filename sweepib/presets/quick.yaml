# Preset "quick": a pipeline check, not a result (64 x 40, h = 7.8e-6 m: 4.5 cells across
# the tube, 2 periods; ~10-30 s per run on one core).
# Measured u_mean error at Wo = 1 (grid ladder, docs/studies/accuracy.md): peristalsis
# -39 % against the 600^2 reference; neuromechanical (k_muscle auto: 13700
# here, extrapolated below the law's 128^2-512^2; peak contraction 0.83 and
# 0.77) 0.277 U against 0.851 U at 600^2 (0.858 at 512^2) on the same-scene
# ladder of docs/studies/contraction.md (its 64^2 run): -67.5 % (the pericardial
# gap is 3 cells); impedance |du| = 0.0008 U (its net flow is zero within ~0.005 U at
# every grid).
# A preset is a mapping of dotted scene keys, applied on top of the base
# scene and under the sweep's own `set:` and grid values.
# Box cropped to 5e-4 x 3.125e-4 m around the loop (same h): 1.15-1.6x faster
# per step (docs/studies/performance.md) at |du_mean| <= 1.5 % (docs/studies/skips.md).
grid.nx: 64
grid.ny: 40
grid.ly: 3.125e-4
time.periods: 2
# The measured error as data (not a scene key; sweepib.scene.presets.error_table
# reads it, the report shows it): the numbers of the comment above.
error_budget:
  quantity: u_mean
  frequency: 1.0            # Hz: the cells were measured at 1 Hz (a cell at another rate has no table value)
  source: grid ladders at Wo = 1, the 64^2 run against the finest run (docs/studies/accuracy.md, docs/studies/contraction.md)
  relative:                 # (u_preset - u_ref) / u_ref
    peristalsis: {1: -0.39}         # 1.658 U against 2.737 U at 600^2 (docs/studies/accuracy.md, grid ladder)
    neuromechanical: {1: -0.675}    # 0.277 U against 0.851 U at 600^2, k_muscle auto (docs/studies/contraction.md)
  absolute:                 # u_preset - u_ref in U: the flow is near zero
    impedance: {1: -0.0008}         # 0.0022 U against 0.0030 U at 600^2 (docs/studies/accuracy.md, grid ladder)
  notes:
    impedance: its net flow is zero within ~0.005 U at every grid (docs/studies/accuracy.md)
