# Host CLI `rig`: `make test-host` runs its tests alone (the end-to-end ones need the firmware
# image and the emulator, built here first). `make demo` (top Makefile) runs host/demo.py.
.PHONY: test-host bench-view

test-host: firmware emulator
	@$(PY) -m pytest -q tests/host

# The live view inside `rig spin`: the keepalive's pace and viewers' delay, alone and with a crowd (JSON).
bench-view: firmware emulator
	@$(PY) tests/view/bench_view.py
