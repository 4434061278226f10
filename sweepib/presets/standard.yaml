# Preset "standard": the default of `make sweep-wo` / `make sweep-freq`
# (128 x 80 cells, h = 3.9e-6 m: 9 cells across the tube; 4 periods; about
# a minute per run on one core, `make sweep-wo` 9.5 min on 2 cores,
# docs/performance.md). Neuromechanical runs use the divergence-free
# coupling (set in sweeps/scenes/neuromechanical.yaml), peristalsis and
# impedance the delta coupling.
# This does NOT meet a 5 % u_mean budget. Measured u_mean error at Wo = 1
# (grid ladders, docs/accuracy.md, docs/coupling.md, docs/contraction.md):
# peristalsis +34 % against the 600^2 reference (+25 % with the walls moved
# out by their measured 0.37 h hydrodynamic offset, structure.wall_offset:
# the error is mostly the gap's resolution; 768^2 and a first-order fit of
# three ladders from 512^2 up put the grid limit at 2.71-2.73 U, within 1 % of
# that reference, docs/wall_offset.md); neuromechanical (k_muscle
# auto, 5780 here) 0.808 U over 2 periods against 0.913, 0.896, 0.858 and
# 0.851 U at 256^2, 384^2, 512^2 and 600^2 on the ladder of the same scene,
# every grid contracting 0.80-0.81 (docs/contraction.md): -5.1 % against
# 600^2 (the ladder rises, then falls and settles: 512^2 is within 0.8 % of
# 600^2; the grid limit is 0.84-0.85 U, so -4 to -5 %); impedance
# |du| = 0.0005 U (its net flow is zero within ~0.005 U at
# every grid). Before k_muscle: auto (fixed 4e3) neuromechanical was -43 to
# -44 % against the 4e3 ladders' limit of 1.20-1.23 U, most of it the
# contraction changing with the grid (0.78 here, 0.87 at 512^2).
# At Wo = 0.3: peristalsis +37 % against 600^2; neuromechanical -8.8 % against
# 256 x 160 with each grid's k_muscle (5800 and 3300, the law's values within
# 2 %; docs/contraction.md; at 4e3: -49 % against a 512^2 run that is itself
# not converged; on the auto ladder, 2 periods, +11 % against 512 x 320,
# whose contraction 0.50-0.52 is still falling, docs/contraction.md).
# At Wo = 16 (settled flow, no finer reference): peristalsis
# 4.19 U on this grid (mean of 12 periods) against 4.35 U on 256 x 160
# (docs/settling.md); neuromechanical 2.97 U (mean of the last third of 12
# periods, k_muscle 4e3) against 2.81 and 3.13 U on 256 x 160 and 384 x 240,
# inside its per-beat scatter of +-15 % (docs/coupling.md).
# The flow depends on resolving the 0.2 d gap at peak contraction (1.8 cells
# here, 7.2 at 512^2). What is within 5 % at Wo = 1: peristalsis from 384^2
# under either coupling (+3.8 % delta, +2.7 % divergence-free);
# neuromechanical at k_muscle auto: 512^2 (+0.8 % against 600^2; 2.8 h
# per 2-period run on one core beside another run; 256^2 and 384^2 are
# +7.2 and +5.3 %); at the fixed 4e3 also only 512^2 was (2-4.5 % below
# that ladder's limit; 93 min per 2-period run on one core). 256^2 gives peristalsis +21 % at about 10x the cost of this preset.
# At the extremes no setting is shown within 5 % for neuromechanical: at
# Wo = 0.3 the 4e3 ladders still rise at 512^2 (divergence-free) and 600^2
# (delta), at Wo = 16 it scatters per beat. Peristalsis at
# Wo = 0.3 is within 1.9 % at 512^2; at Wo = 16 (with
# mechanism.conserve_lumen) the two couplings are still 9 % apart at
# 512 x 320 and neither ladder has converged (docs/coupling.md).
# Time-step error at 128^2: < 0.03 %.
# Run length (docs/settling.md, docs/coupling.md): peristalsis settles within
# 0.1 U in 1-2 periods at every Wo. Neuromechanical under the delta coupling
# does not settle at Wo >= 4: its loop loses lumen through the immersed walls
# (12-17 % in 8 periods at Wo = 16) and its flow decays toward 0.02-0.2 U.
# Under the divergence-free coupling (this preset's) the lumen is kept
# (-0.2 % in 12 periods) and the flow stays at about 3 U at Wo 4-16; a
# 4-period mean carries part of the +-15 % per-beat scatter (see `u_drift`).
# Box cropped to 5e-4 x 3.125e-4 m around the loop (same h): 1.2-1.6x faster
# per step (docs/performance.md) at |du_mean| <= 1.5 % (docs/skips.md).
grid.nx: 128
grid.ny: 80
grid.ly: 3.125e-4
time.periods: 4
