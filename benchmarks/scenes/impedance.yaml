# the sweeps' scene as it is (benchmarks/scenes/neuromechanical.yaml says why this folder exists)
base: ../../sweeps/scenes/impedance.yaml
