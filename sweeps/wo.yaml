# Figure "u/U vs Womersley number": the three mechanisms x Wo at f = 1 Hz.
# The viscosity follows Wo (mu = rho d^2 2 pi f / Wo^2).
#   sweepib sweep sweeps/wo.yaml [--preset quick|standard|paper]   -> results/wo.nc
name: wo
scenes:
  mechanism:                      # coordinate `mechanism`: one base scene per label
    peristalsis: scenes/peristalsis.yaml
    impedance: scenes/impedance.yaml
    neuromechanical: scenes/neuromechanical.yaml
preset: standard
set:
  time.frequency: 1.0
grid:
  fluid.wo: [0.3, 0.5, 1, 2, 4, 8, 16]
