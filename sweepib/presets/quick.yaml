# Preset "quick": smoke-test resolution, seconds per run (64 x 64: 4.5 cells
# across the tube, 2 periods). Error against the reference: see
# docs/accuracy.md (large; this preset is for checking the pipeline).
# A preset is a mapping of dotted scene keys, applied on top of the base
# scene and under the sweep's own `set:` and grid values.
grid.nx: 64
grid.ny: 64
time.periods: 2
