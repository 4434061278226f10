# Preset "standard": the default of `make sweep-wo` / `make sweep-freq`
# (128 x 80 cells, h = 3.9e-6 m: 9 cells across the tube; 4 periods;
# `make sweep-wo` 8.6-11 min on 2 cores from a fresh clone, docs/goal.md, docs/performance.md).
# Box cropped to 5e-4 x 3.125e-4 m around the loop (same h): 1.2-1.6x faster
# per step (docs/performance.md) at |du_mean| <= 1.5 % (docs/skips.md).
# The delta coupling (peristalsis, impedance) takes Roma et al.'s 3-point
# kernel here (the scenes and `paper` keep the SPEC's cosine one): on this
# grid it takes peristalsis from +35 % to +5.3 % at Wo = 1 and from +37 % to
# +1.5 % at Wo = 0.3 against the 600^2 references, at 1.17x the steps
# (docs/kernel.md). Neuromechanical runs use the divergence-free coupling
# (set in sweeps/scenes/neuromechanical.yaml), whose Peskin kernel the key
# does not change.
# This does NOT meet a 5 % u_mean budget everywhere. `make bench-goal` measures it in one command
# (docs/goal.md, 2026-12-21): `make sweep-wo` 8.6 min; 4 of 21 cells within 5 % of a converged
# reference, 12 outside, 5 without one; roundoff alone (other FFT plans) moves neuromechanical
# pumping at Wo = 2 by 34 %, where one beat nearly closes the heart. The errors below were
# measured under FFTW_MEASURE, the default until then (docs/planner.md). Measured u_mean error,
# 2-period runs from rest against the finest grid of each ladder:
# - where the loop sits in its cells (the 3-point kernel's doing: the cosine
#   kernel's band is 1.6 %, at +36 %) moves peristalsis here by 23 % (Wo = 1),
#   15 % (Wo = 0.3), 28-41 % (Wo 2-8) and 35 % (Wo = 16, settled): -16 ... +5 %
#   and -13 ... +2 % against 600^2, -29 ... +9 % at Wo 0.5-8 (4 periods)
#   against 384 x 240, over four placements (`grid.shift_y`), this box being
#   the highest at every Wo (+5.3 % at Wo 1, +6.5 ... +8.7 % at Wo 0.5-8);
#   neuromechanical by 3.6 % (docs/placement.md). Of the grids measured only
#   256 x 160 holds peristalsis within 5 % of 384 x 240 at Wo 0.5-8 in this
#   box (+0.8 ... +1.9 %; its runs take about 5x as long). 512 x 320 confirms
#   384 x 240 at Wo = 2 (-0.2 %) but not at Wo = 8, where the placement means
#   fall 3.65, 3.42, 3.13 U from 256 x 160 to 512 x 320: a first-order fall of
#   about 7 h / d, whose limit without beams is about 2.54 U (walls moved out
#   of the gap, docs/wo8_limit.md): this box is +51 % against it, 512 x 320
#   +26 % (with the SPEC's beams the ladder has no limit: their force at the
#   cosine bump's edges grows with the grid);
#   at Wo = 4 512 x 320 is 4.4 % below 384 x 240 (this box +12.7 % against it),
#   and this box is +45 % against that Wo's limit without beams, about 2.42 U.
#   Over the first quarter period the walls' first-order error is 1.5-2.1 h / d
#   at Wo 0.3-2 and 10-12 h / d at Wo 4-8, and on this grid no
#   structure.wall_offset from 0 to 0.75 h holds 5 % at Wo >= 4 (docs/wo8_limit.md).
#   160 x 100 holds peristalsis at Wo <= 1 within 5 % at every placement but
#   spans -14 ... +1 % at Wo 2-8 against 384 x 240 (-9 to -12 % in this box), so it was not
#   adopted (its `make sweep-wo`: 18 min 19 s);
# - peristalsis: +5.3 % (Wo = 1), +1.5 % (Wo = 0.3), +14 % (Wo = 16, where a
#   2-period mean is a start-up; the settled flow has converged with neither
#   kernel by 256 x 160, nor with the 3-point one by 512 x 320: 4.65, 3.77,
#   4.00, 4.34, 3.81 U from 128 x 80 up) against 600^2 (docs/kernel.md);
# - impedance: |du| <= 0.005 U at Wo <= 1 (its net flow is zero there); at
#   Wo = 16 -0.086 U here against -0.045 U on 256 x 160 (cosine kernel
#   -0.014 and -0.055 U); at Wo 2, 4 and 8 (4 periods) off by 0.004, 0.012 and 0.035 U against
#   384 x 240 (-0.004, -0.007 and -0.027 U; docs/placement.md);
# - neuromechanical (k_muscle auto, 5780 here; every grid contracts 0.80-0.81):
#   at Wo = 1 0.808 U over 2 periods against 0.851 U at 600^2 (-5.1 %), but as
#   run here (4 periods) 0.786 U: -7.6 % against 600^2's 2 periods, -10.8 %
#   against 384 x 240's 4 (itself +4 % on 600^2), so about -8 %. The -5 % of 2
#   periods is a cancellation: the law's stiffer muscle closes twice as much of
#   the heart as at 600^2, and this grid pumps half as much per closure
#   (docs/contraction.md; not a time-step error: dt / 2 to dt / 8 move it by at
#   most 2 %). 256^2 and 384^2 are +4 to +5 % in the second period; only 512^2
#   is within 1 % over 2 periods (2.8 h per 2-period run on one core).
#   At Wo = 0.3 +11 % against 512 x 320 (second period -3.6 %), whose contraction
#   (0.50-0.52) is still falling; at Wo = 16 the flow scatters +-15 % per beat
#   (docs/coupling.md): no 5 % claim at either. At Wo 0.5, 2, 4, 8 (4 periods):
#   -9.5, +7.1, +3.0, -0.8 % against 384 x 240 (-9.8, +2.9, -3.1, +17.5 %
#   moved half a cell), the beats scattering by up to +-30 % about a 4-period
#   mean; 256 x 160 is +5.7, +9.5 and +6.1 % at Wo 2-8, so no grid up to it
#   holds 5 % there (docs/placement.md); at Wo = 2 512 x 320 is 1.2 % below
#   384 x 240, so this grid's +7.1 % is +8.4 % against it.
# Time-step error at 128^2: < 0.03 %.
# Run length (docs/settling.md, docs/coupling.md): peristalsis settles within
# 0.1 U in 1-2 periods at every Wo. Under the divergence-free coupling the
# neuromechanical loop keeps its lumen (-0.2 % in 12 periods) and its flow
# stays at about 3 U at Wo 4-16; a 4-period mean carries part of the +-15 %
# per-beat scatter (see `u_drift`).
grid.nx: 128
grid.ny: 80
grid.ly: 3.125e-4
time.periods: 4
solver.delta_kernel: three_point
