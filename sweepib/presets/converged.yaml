# Preset "converged": every cell of a sweep with its error band. Each cell runs on
# three grids of `standard`'s cropped box (128 x 80, 192 x 120, 256 x 160: 9, 13.5
# and 18 cells across the tube, refinement 1.5 and 1.33) and, for neuromechanical
# pumping, as members on the coarsest grid with the fluid's density times
# 1 + eps (eps = 0, 1e-10, 2e-10 first; 3e-10 and 4e-10 added when the first three's
# prediction half-width exceeds 5 % of max(|u_mean|, 0.1 U): 4.97 sd at three
# members, 3.04 sd at five). The cube's u_mean is the finest grid's; its
# u_mean_error is the 95 % band: the Grid Convergence Index of the three levels
# (sweepib/analysis/uncertainty.py; order 1 where only two levels finished: the
# walls' error is first order, docs/studies/accuracy.md) combined with the
# members' scatter (a 1e-10 perturbation spreads a 4-period mean of
# neuromechanical pumping by 12-20 % on 128 x 80 and 2.1-4.5 % on 256 x 160 at
# Wo >= 2, docs/studies/goal.md, so the coarse members bound the fine run's scatter).
# Cost: `make sweep-wo` runs 85 jobs in 49 min on 2 cores from a fresh clone, 8.5x `standard`
# on the same machine (docs/studies/uncertainty.md, "Cost").
# The box settings are `standard`'s (docs/studies/performance.md, docs/studies/skips.md).
grid.ly: 3.125e-4
time.periods: 4
solver.delta_kernel: three_point
# The converge: block (sweepib.scene.presets.convergence reads it; not scene keys):
#   levels:  dotted keys that vary together along the cube's `level` dim, coarsest first
#   order:   the measured order used where only two levels finished
#   notes:   per mechanism, what its band does not say (added to u_mean_error_method)
#   members: key, relative perturbations (the first 0), the mechanisms that get them;
#            first, add, tolerance: run `first` members, then `add` more at a time while
#            their band exceeds `tolerance` x max(|u_mean|, 0.1 U), up to all of them
converge:
  source: three-level GCI (ASME V&V 20) and perturbed members; docs/guide/errors.md
  levels:
    grid.nx: [128, 192, 256]
    grid.ny: [80, 120, 160]
  order: 1.0
  notes:
    peristalsis: at Wo 4-8 the SPEC's wall beams, whose force at the cosine bump's edges grows as
      ds^-2, keep the ladder from converging up to 512 x 320 (docs/studies/wo8_ladder.md); without
      beams its limit is about 2.41 U (Wo 4) and 2.54 U (Wo 8), docs/studies/wo8_limit.md; the band
      is of this ladder, not of a grid limit
  members:
    key: fluid.rho
    relative: [0.0, 1.0e-10, 2.0e-10, 3.0e-10, 4.0e-10]
    mechanisms: [neuromechanical]
    first: 3
    add: 2
    tolerance: 0.05
