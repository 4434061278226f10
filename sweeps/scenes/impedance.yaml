base: base.yaml
mechanism:
  name: impedance
  center: 0.2       # pinch at 0.2 L from the inflow end (off centre)
  width: 0.1
