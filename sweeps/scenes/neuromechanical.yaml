base: base.yaml
structure:
  pericardium: true   # the heart contracts inside a fluid-filled sac (SPEC section 4)
mechanism:
  name: neuromechanical
  conduction: coupled
  pacemaker: 0.2      # off centre: fronts run both ways, the longer one to the outflow end
  k_muscle: 4.0e3     # N/m^3: peak contraction 0.80 at Wo=1, f=1 Hz, 128x128 (docs/calibration.md)
