# spinrig.sim: `make bench-sim` measures the simulation's speed and accuracy (last line: one JSON object).
.PHONY: bench-sim sim-profile

bench-sim: setup
	@$(PY) tests/sim/bench_sim.py

# Regenerate the built-in `rig` profile (sim/data/rig.toml) from the essay's measurements.
sim-profile: setup
	@$(PY) -m spinrig.sim.fitting --write
