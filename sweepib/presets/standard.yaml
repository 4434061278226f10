# Preset "standard": the default of `make sweep-wo` / `make sweep-freq`
# (128 x 80 cells, h = 3.9e-6 m: 9 cells across the tube; 4 periods; about
# a minute per run on one core, `make sweep-wo` 10.5 min on 2 cores,
# docs/performance.md).
# This does NOT meet a 5 % u_mean budget. Measured u_mean error at Wo = 1
# against the 600^2 reference (grid ladder, docs/accuracy.md): peristalsis
# +34 %, neuromechanical -53 % (-56 % against the grid limit of 1.20-1.22 U
# that the ladders of both couplings extrapolate to), impedance
# |du| = 0.0005 U (its net flow is zero within ~0.005 U at every grid).
# At Wo = 0.3, against 600^2: peristalsis +37 %, neuromechanical -43 %; at
# Wo = 16 the 2-period ladder measures a start-up transient (+27 % / -1 %, see
# below). The flow depends on resolving the 0.2 d gap at peak contraction
# (1.8 cells here, 7.2 at 512^2). What is within 5 % at Wo = 1: peristalsis
# from 384^2 under either coupling (+3.8 % delta, +2.7 % divergence-free);
# neuromechanical only with solver.coupling: divergence_free at 512^2 (2-3 %
# below the grid limit; 93 min per 2-period run on one core). The delta
# coupling's 512^2 and 600^2 runs are 9-11 % and 6-8 % low. 256^2 gives
# peristalsis +21 %, neuromechanical -23 % at about 10x the cost of this
# preset. At the extremes no setting is shown within 5 % for
# neuromechanical: at Wo = 0.3 it still rises at 600^2 (delta) and at 384^2
# (divergence-free), at Wo = 16 it scatters per beat. Peristalsis at
# Wo = 0.3 is within 1.9 % at 512^2; at Wo = 16 (with
# mechanism.conserve_lumen) the two couplings are still 9 % apart at
# 512 x 320 and neither ladder has converged (docs/coupling.md).
# Time-step error at 128^2: < 0.03 %.
# Run length (docs/settling.md): peristalsis settles within 0.1 U in 1-2
# periods at every Wo. Neuromechanical at Wo >= 4 does not settle: the loop
# loses lumen through the immersed walls (12-17 % in 8 periods at Wo = 16)
# and its flow decays from ~2.5 U in the first periods toward 0.02-0.2 U, so
# its 4-period u_mean there is a start-up value (see `lumen`, `u_drift`).
# solver.coupling: divergence_free keeps the lumen and a sustained flow of
# ~3 U at Wo 4-16 (+-15 % per beat, and not grid-converged at Wo 16:
# docs/coupling.md); the default coupling stays delta. Peristalsis under it
# needs mechanism.conserve_lumen: true (the SPEC wave takes 2 % of the lumen).
# Box cropped to 5e-4 x 3.125e-4 m around the loop (same h): 1.2-1.6x faster
# per step (docs/performance.md) at |du_mean| <= 1.5 % (docs/skips.md).
grid.nx: 128
grid.ny: 80
grid.ly: 3.125e-4
time.periods: 4
