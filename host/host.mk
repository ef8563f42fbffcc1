# Host CLI `rig`: `make test-host` runs its tests alone (the end-to-end ones need the firmware
# image and the emulator, built here first). `make demo` (top Makefile) runs host/demo.py.
.PHONY: test-host

test-host: firmware emulator
	@$(PY) -m pytest -q tests/host
