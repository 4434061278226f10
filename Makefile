# sweepib: every target bootstraps .venv (and installs the package) on first use.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
SCENE  ?= sweeps/scenes/peristalsis.yaml
SET    ?= --set grid.nx=128 --set grid.ny=128 --set time.periods=1
OUT    ?= results/run.nc
PRESET ?= standard
HEARTS ?= sweeps/hearts.yaml
JOBS   ?= 2
BACKEND ?= loky
SCHEDULER ?=

.PHONY: all run test check-long check check-docs sweep-wo sweep-freq report bench bench-stability bench-step bench-accuracy bench-settling bench-coupling bench-contraction bench-wall-offset bench-kernel bench-placement bench-wo8-ladder bench-wo8-limit bench-goal uncertainty calibrate fftw-plans clean-venv

all: run

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

## run one scene (small default: peristalsis, 128x128, one period)
run: $(STAMP)
	$(BIN)/sweepib run $(SCENE) $(SET) -o $(OUT)

## the unit and verification suite, one worker per core, each test file on one worker (its fixtures built once);
## the long-horizon stability runs are check-long's
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile -m "not long"

## the long-horizon stability runs (dt: auto outlasts instabilities that 200-step probes miss; 3 runs of 1-2 min,
## one process each: on 2 cores they end in about half their sum, where two workers leave one core idle at the end)
check-long: $(STAMP)
	$(BIN)/python -m pytest -q -n 3 --dist load -m long

## what CI runs: the suite, the long runs, the studies' pages
check: test check-long check-docs

## every page of docs/studies/ rebuilt from the kept cubes (results/bench/, results/reference/) in a clean
## copy of the tracked files, compared byte for byte with the committed one (nothing is rerun; about 3 min)
check-docs: $(STAMP)
	$(BIN)/python -m pytest -q -p no:cacheprovider validation/tests

## the paper's sweeps: run (resumable; finished jobs are skipped), gather -> results/<sweep>.nc, plot
## PRESET=quick|standard|paper, JOBS=N, BACKEND=loky|dask, SCHEDULER=tcp://HOST:PORT (dask)
sweep-wo sweep-freq: $(STAMP)
	$(BIN)/sweepib sweep sweeps/$(@:sweep-%=%).yaml --preset $(PRESET) --jobs $(JOBS) --backend $(BACKEND) $(if $(SCHEDULER),--scheduler $(SCHEDULER))
	$(BIN)/sweepib plot results/$(@:sweep-%=%).nc

## the whole study as one page: runs what is missing of both sweeps (+ one snapshot run per
## mechanism, + one run of each heart of HEARTS on its own grid: sweeps/hearts.yaml, the Ciona-sized
## heart, about 5 min; HEARTS=none leaves it out), then results/report/index.html and report.md.
## PRESET=quick|standard|converged|paper
report: $(STAMP)
	$(BIN)/sweepib report --preset $(PRESET) --hearts $(HEARTS) --jobs $(JOBS) --backend $(BACKEND) $(if $(SCHEDULER),--scheduler $(SCHEDULER))

## the studies (python -m validation.<study>) and the performance benchmarks (python -m benchmarks.<name>):
## pages in docs/studies/, data in results/bench/
bench: bench-stability bench-step bench-accuracy bench-settling bench-coupling bench-contraction bench-wall-offset bench-kernel bench-placement bench-wo8-ladder bench-wo8-limit bench-goal

## largest stable dt map, fitted law, dt: auto and divergence checks -> docs/studies/stability.md,
## long runs where beams set the step -> docs/studies/stability_long.md, and the map again with the
## defaults' 3-point kernel and divergence-free coupling -> docs/studies/stability_defaults.md, and waves
## steeper than the SPEC's past their rise -> docs/studies/stability_steep.md
bench-stability: $(STAMP)
	$(BIN)/python -m validation.stability
	$(BIN)/python -m validation.stability_long
	$(BIN)/python -m validation.stability_defaults
	$(BIN)/python -m validation.stability_steep

## one step against the FFT floor and a NumPy step, 128-600^2, 1 and 2 threads -> docs/studies/performance.md;
## a stage with the Fourier solve fused into FFTW's 1D passes against the solver's own -> docs/studies/fused_solve.md;
## the step under FFTW_ESTIMATE and the shipped plans against FFTW_MEASURE, and whether each gives the same bits in fresh processes
## -> docs/studies/planner.md; what a second thread buys one run, and row-parallel grid kernels beside FFTW -> docs/studies/threads.md
bench-step: $(STAMP)
	$(BIN)/python -m benchmarks.step_cost
	$(BIN)/python -m benchmarks.fused_solve
	$(BIN)/python -m benchmarks.planner
	$(BIN)/python -m benchmarks.threads

## run time against error: grid/dt ladders, Wo extremes, skips -> docs/studies/accuracy.md, docs/studies/skips.md (resumable)
bench-accuracy: $(STAMP)
	$(BIN)/python -m validation.accuracy

## periods to settle from rest by mechanism and Wo, and the loop's lumen area -> docs/studies/settling.md (resumable)
bench-settling: $(STAMP)
	$(BIN)/python -m validation.settling

## delta against divergence-free coupling: step cost, lumen and settling, Wo = 1 ladder -> docs/studies/coupling.md (resumable)
bench-coupling: $(STAMP)
	$(BIN)/python -m validation.coupling

## neuromechanical peak contraction and u_mean against k_muscle, grid by grid -> docs/studies/contraction.md (resumable)
bench-contraction: $(STAMP)
	$(BIN)/python -m validation.contraction

## where a wall of points' no-slip surface lies (steady channel flow), and the peristalsis ladders
## with the walls moved out by it -> docs/studies/wall_offset.md (resumable)
bench-wall-offset: $(STAMP)
	$(BIN)/python -m validation.wall_offset --jobs $(JOBS)

## the 3-point delta kernel against the 4-point one: peristalsis grid ladders at Wo 0.3, 1, 16 and the
## largest stable step of each -> docs/studies/kernel.md (resumable)
bench-kernel: $(STAMP)
	$(BIN)/python -m validation.kernel --jobs $(JOBS)

## u_mean against where the loop sits in its cells (grid.shift_y), at the standard preset:
## peristalsis at Wo 0.3, 1 (also with a wider gap and the cosine kernel), 0.5, 2-8 and 16; neuromechanical at Wo 0.5-8;
## impedance at Wo 0.5 and 2-8; Wo 0.5-8 against a 384 x 240 run, Wo 2 and 8 against 512 x 320, Wo 8 at 384 x 240
## and 512 x 320 over placements -> docs/studies/placement.md (resumable)
bench-placement: $(STAMP)
	$(BIN)/python -m validation.placement --jobs $(JOBS)

## peristalsis at Wo = 8, 128 x 80 to 512 x 320, without advection, with third-order upwind advection (the two
## coarse grids), with a 0.5 d gap, on 448 x 280, at half 512 x 320's step and without the walls' beams, against
## the default ladder -> docs/studies/wo8_ladder.md (resumable; about 4 h 30 min of one core)
bench-wo8-ladder: $(STAMP)
	$(BIN)/python -m validation.wo8_ladder --jobs $(JOBS)

## peristalsis at Wo = 8 without beams, the walls moved out by 0, 0.37 and 0.77 h: the first quarter period on
## 256 x 160 to 1024 x 640, two periods at 0.77 h to 640 x 400, two with the SPEC's beams to 512 x 320, and the
## quarter period at Wo = 4, then at Wo 0.3, 1, 2 and 16 (384 x 240 to 768 x 480) and at every Wo on 128 x 80 to
## 256 x 160 at offsets 0-0.75 h, and two periods at Wo = 4 to 640 x 400 -> docs/studies/wo8_limit.md (resumable; about
## 6 h of one core)
bench-wo8-limit: $(STAMP)
	$(BIN)/python -m validation.wo8_limit --jobs $(JOBS)

## the goal: `make sweep-wo` at standard timed in a fresh clone of HEAD, each u_mean against the finest kept
## run of its scene, the same sweep under FFTW_MEASURE plans, and neuromechanical runs perturbed by 1e-10
## -> docs/studies/goal.md (about an hour on both cores: a timing, run it alone)
bench-goal: $(STAMP)
	$(BIN)/python -m validation.goal

## the converged preset: `make sweep-wo PRESET=converged` timed from a fresh clone of HEAD, its error bands against
## the finer runs kept (about 50 min on both cores: a timing, run it alone; --analyse-only reads what is kept)
## -> docs/studies/uncertainty.md
uncertainty: $(STAMP)
	$(BIN)/python -m validation.uncertainty

## re-measure the FFT plans shipped with the package (sweepib/core/fluid/fftw_wisdom.txt, the default solver.fft_planner):
## changes the bits of every default run on a shipped grid; only for a new FFTW or a new kind of machine
fftw-plans: $(STAMP)
	$(BIN)/python -m benchmarks.shipped_plans

## neuromechanical muscle calibration at Wo = 1, 1 Hz -> docs/studies/calibration.md
calibrate: $(STAMP)
	$(BIN)/python -m validation.calibrate_neuromechanical --nx 128 --periods 2 4e3 5e3 --couplings delta divergence_free

clean-venv:
	rm -rf $(VENV)
