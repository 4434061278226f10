# Preset "standard": the default of `make sweep-wo` / `make sweep-freq`
# (128 x 128: 9 cells across the tube; 4 periods; ~2 min per run on one
# core, `make sweep-wo` ~15 min on 2 cores).
# Measured u_mean error at Wo = 1 against the finest run of the grid ladder
# (384^2, docs/accuracy.md): peristalsis +29 %, neuromechanical -46 %,
# impedance |du| = 0.005 U (its flow is ~0.001-0.007 U). This does NOT meet
# a 5 % budget; no grid coarser than 384^2 does, because the flow depends on
# resolving the 0.2 d gap at peak contraction (1.8 cells here, 5.4 at
# 384^2) and 384^2 itself is not converged for peristalsis. 256^2 gives
# peristalsis +17 %, neuromechanical -12 % at about 10x the cost.
# Time-step error at 128^2: < 0.03 %.
# Box cropped to 5e-4 x 3.125e-4 m around the loop (same h): 1.24-1.47x faster
# per step (docs/performance.md) at |du_mean| <= 1.5 % (docs/skips.md).
grid.nx: 128
grid.ny: 80
grid.ly: 3.125e-4
time.periods: 4
