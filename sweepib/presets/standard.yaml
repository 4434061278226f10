# Preset "standard": the default resolution of `make sweep-wo` / `make sweep-freq`.
# PROVISIONAL numbers: the performance study (issue 5) will replace them with
# the cheapest setting whose u_mean error is <= 5 % across Wo 0.3-16, and
# record that error and the cost here.
grid.nx: 128
grid.ny: 128
time.periods: 4
