base: base.yaml
structure:
  pericardium: true   # the heart contracts inside a fluid-filled sac (SPEC section 4)
mechanism:
  name: neuromechanical
  conduction: coupled
  pacemaker: 0.2      # off centre: fronts run both ways, the longer one to the outflow end
  # N/m^3 from the grid spacing: peak contraction 0.80 at Wo = 1, f = 1 Hz on every grid (5780 at
  # 128^2 to 2310 at 600^2; docs/studies/contraction.md). A number fixes it (4e3: calibrated at 128^2 only).
  # `calibrate` finds it per scene so the first beat peaks at 0.80 +- 0.02 (cached; 1-6 one-beat runs).
  # The default stays `auto` (docs/studies/calibrate_wo.md): above Wo = 2 a much weaker muscle reaches
  # the first-beat peak (at standard: 1/7 of the law at Wo 4, its bound 1/30 at Wo 8, and at Wo 16 not
  # even the bound) and u_mean falls 66 % and 99 % against auto; at 256 x 160, Wo 0.3 the muscles that would
  # reach 0.80 trip the CFL limit at dt auto. Changing it would change every neuromechanical digest.
  k_muscle: auto
solver:
  # sealed walls: the loop keeps its lumen (-0.14 % against -12.4 % over 8 periods at Wo = 16) and
  # the flow at Wo >= 4 is sustained instead of decaying with the leak (docs/studies/coupling.md)
  coupling: divergence_free
