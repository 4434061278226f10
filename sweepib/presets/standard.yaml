# Preset "standard": the default of `make sweep-wo` / `make sweep-freq`
# (128 x 80 cells, h = 3.9e-6 m: 9 cells across the tube; 4 periods).
# Cost: `make sweep-wo` 5.8 min on 2 cores from a fresh clone (docs/studies/goal.md).
# Box cropped to 5e-4 x 3.125e-4 m around the loop (same h): 1.15-1.6x faster
# per step (docs/studies/performance.md) at |du_mean| <= 1.5 % (docs/studies/skips.md).
# The delta coupling (peristalsis, impedance) takes Roma et al.'s 3-point
# kernel here (the scenes and `paper` keep the SPEC's cosine one): on this
# grid it takes peristalsis from +35 % to +5.3 % at Wo = 1 against 600^2
# (docs/studies/kernel.md). Neuromechanical runs use the divergence-free coupling
# (set in sweeps/scenes/neuromechanical.yaml), whose Peskin kernel the key
# does not change.
# Measured u_mean error, `make sweep-wo` against the finest kept run of each
# cell (docs/studies/goal.md, per cell there): this does NOT meet a 5 %
# budget everywhere: 4 of 21 cells within 5 %, 12 outside, 5 without a
# converged reference.
# - peristalsis: +1.5 % (Wo 0.3), +5.3 ... +8.4 % (Wo 0.5-2), +12.7, +20.3 and
#   +15.3 % (Wo 4, 8, 16). Moving the box by fractions of a cell moves it by
#   15-41 % on this grid (docs/studies/placement.md). At Wo 4-8 the grids still fall
#   toward a limit (without the walls' beams) of about 2.41 and 2.54 U, this
#   grid +45 and +51 % against it; 5 % there needs a tube 200-230 cells across
#   (docs/studies/wo8_limit.md).
# - impedance: within 0.005 U at Wo <= 2 (it pumps almost nothing there);
#   off by 0.012-0.041 U at Wo 4-16.
# - neuromechanical: -9.6 % (Wo 0.5), -5.2 % (Wo 1); at Wo >= 2 perturbing the
#   fluid's density by 1e-10 spreads a 4-period mean by 12-20 % on this grid
#   (2.1-4.5 % on 256 x 160), so one run there holds no 5 % claim.
# - time-step error < 0.03 %; peristalsis settles in 1-2 periods (docs/studies/settling.md).
# 256 x 160 holds peristalsis within 5 % of 384 x 240 at Wo 0.5-8 (not converged
# itself at Wo >= 4) but takes about 5x as long per run (docs/studies/placement.md), so
# it is not the default.
grid.nx: 128
grid.ny: 80
grid.ly: 3.125e-4
time.periods: 4
solver.delta_kernel: three_point
# The measured error as data (not a scene key; sweepib.scene.presets.error_table
# reads it, the report shows it): the cells of docs/studies/goal.md that the comment
# above sums up, each against the finest kept run of its cell.
error_budget:
  quantity: u_mean
  frequency: 1.0            # Hz: the cells were measured at 1 Hz (a cell at another rate has no table value)
  source: make sweep-wo at standard against the finest kept run of each cell (docs/studies/goal.md)
  relative:                 # (u_preset - u_ref) / u_ref
    peristalsis:            # 0.3, 1, 16 vs 600^2 full box (2 periods); 0.5 vs 384 x 240; 2-8 vs 512 x 320
      {0.3: 0.015, 0.5: 0.084, 1: 0.053, 2: 0.067, 4: 0.127, 8: 0.203, 16: 0.153}
    neuromechanical:        # 0.5 vs 384 x 240; 1 vs 600^2 full box (2 periods)
      {0.5: -0.096, 1: -0.052}
  absolute:                 # u_preset - u_ref in U: the flow is near zero
    impedance:              # 0.5, 1, 16 vs 256 x 160; 2-8 vs 384 x 240
      {0.5: 0.0018, 1: 0.0001, 2: -0.0038, 4: -0.0117, 8: -0.0348, 16: -0.0408}
  notes:
    peristalsis: moving the box by fractions of a cell moves u_mean by 15-41 % on this grid (docs/studies/placement.md)
    impedance: Wo 0.3 has no finer run kept; at Wo <= 1 every grid kept pumps within 0.005 U of zero
    neuromechanical: no claim at Wo 0.3 (its reference has not converged) nor at Wo >= 2 (a 1e-10 density
      perturbation spreads a 4-period mean by 12-20 %, docs/studies/goal.md)
