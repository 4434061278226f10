base: base.yaml
mechanism:
  name: peristalsis
  width: 0.2        # bump width / L
  wave: coupled     # the wave crosses the heart section once per period
