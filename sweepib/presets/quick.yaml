# Preset "quick": smoke-test resolution (seconds to a minute per run).
# PROVISIONAL numbers: the performance study (issue 5) will replace them and
# record the measured u_mean error and cost here.
# A preset is a mapping of dotted scene keys, applied on top of the base
# scene and under the sweep's own `set:` and grid values.
grid.nx: 96
grid.ny: 96
time.periods: 2
