# Preset "quick": a pipeline check, not a result (64 x 40, h = 7.8e-6 m: 4.5 cells across
# the tube, 2 periods; ~10-30 s per run on one core).
# Measured u_mean error at Wo = 1 (grid ladder, docs/accuracy.md): peristalsis
# -39 % against the 600^2 reference; neuromechanical -85 % against the grid
# limit of 1.20-1.23 U (0.186 U under the divergence-free coupling its scene
# uses, in the sample report's 64 x 40 run; the delta coupling's 64^2 point
# was -95 %; the pericardial gap is 3 cells); impedance |du| = 0.0008 U (its
# net flow is zero within ~0.005 U at every grid).
# A preset is a mapping of dotted scene keys, applied on top of the base
# scene and under the sweep's own `set:` and grid values.
# Box cropped to 5e-4 x 3.125e-4 m around the loop (same h): 1.2-1.6x faster
# per step (docs/performance.md) at |du_mean| <= 1.5 % (docs/skips.md).
grid.nx: 64
grid.ny: 40
grid.ly: 3.125e-4
time.periods: 2
