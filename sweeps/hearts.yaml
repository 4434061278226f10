# Hearts other than the SPEC's, one run each, shown as extra rows of the report's
# signature tables beside the SPEC's three mechanisms:
#   sweepib report --hearts sweeps/hearts.yaml     (make report passes it; HEARTS=none to leave it out)
# The presets do not apply here (they crop the SPEC's box): each heart runs on its own grid.
# ciona: the Ciona-sized heart of the paper group's own code (docs/studies/ciona.md), its
# first beat on its own 256^2 grid: u/U 5.37, peak contraction 0.754; 454-460 s on one
# loaded core.
name: hearts
scenes:
  mechanism:
    ciona: scenes/ciona.yaml
preset: none
set:
  time.periods: 1
  outputs.boundary: false
