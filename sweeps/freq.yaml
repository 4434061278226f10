# Figure "u/U vs heart rate": neuromechanical pumping x frequency x conduction
# mode, at the fixed viscosity of Wo = 1 at 1 Hz:
#   mu = rho d^2 (2 pi 1 Hz) / 1^2 = 1025 (3.5e-5)^2 2 pi = 7.8893e-6 Pa s
# so Wo = sqrt(f / 1 Hz) varies with the frequency.
#   sweepib sweep sweeps/freq.yaml [--preset quick|standard|paper]   -> results/freq.nc
name: freq
scene: scenes/neuromechanical.yaml
preset: standard
set:
  fluid.mu: 7.889324551327367e-06
grid:
  mechanism.conduction: [coupled, constant]
  time.frequency: [0.3, 0.5, 0.8, 1.0, 1.3, 1.6, 1.9, 2.2]
