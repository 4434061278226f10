base: base.yaml
structure:
  pericardium: true   # the heart contracts inside a fluid-filled sac (SPEC section 4)
mechanism:
  name: neuromechanical
  conduction: coupled
  pacemaker: 0.2      # off centre: fronts run both ways, the longer one to the outflow end
  k_muscle: 4.0e3     # N/m^3: peak contraction 0.80 at Wo=1, f=1 Hz, 128x128 (docs/calibration.md)
solver:
  # sealed walls: the loop keeps its lumen (-0.14 % against -12.4 % over 8 periods at Wo = 16) and
  # the flow at Wo >= 4 is sustained instead of decaying with the leak (docs/coupling.md)
  coupling: divergence_free
