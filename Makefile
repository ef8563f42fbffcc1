# spinrig: `make demo` shows the emulated rig working, `make test` runs every test.
# Each target provisions what it needs (firmware/toolchain/provision.sh), once.
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
.DEFAULT_GOAL := help

VENV := .venv
PY   := $(VENV)/bin/python
PIO  := $(VENV)/bin/pio
RIG  := $(VENV)/bin/rig
ELF  := .pio/build/uno/firmware.elf
PORT ?=

export PLATFORMIO_CORE_DIR := $(CURDIR)/.pio-core
export PLATFORMIO_DISABLE_UPGRADE_CHECK := true
export PLATFORMIO_SETTING_ENABLE_TELEMETRY := No

.PHONY: help setup firmware flash test test-quick demo clean lint format

# Each area adds its own targets (protocol, fuzz, emulator, bench-*) in a fragment beside its
# code, and appends to TEST_DEPS what `make test` must build first.
TEST_DEPS :=
include $(sort $(wildcard protocol/*.mk firmware/*.mk firmware/emulator/*.mk sim/*.mk host/*.mk))

help:
	@echo "make demo            provision, build, run 'rig --port emu:// spin -10' on the emulated rig"
	@echo "make test            provision, build, run the whole test suite"
	@echo "make test-quick      the same without the tests marked slow (kill points, fuzz, browsers ...)"
	@echo "make setup           Debian packages, .venv, PlatformIO core dir (once)"
	@echo "make firmware        build the Uno image and print its flash/RAM use"
	@echo "make flash           upload to a real Uno (PORT=/dev/ttyACM0, else the one Uno found)"
	@echo "make emulator        build the emulated rig (simavr harness)"
	@echo "make lint            ruff (lint + format check) and clang-format check"
	@echo "make format          apply ruff format and clang-format"
	@echo "make protocol        regenerate header, tables, PROTOCOL.md from protocol/spec.toml"
	@echo "make protocol-check  fail if the generated protocol files are stale"
	@echo "make fuzz            1e6-input sanitizer fuzz of the firmware's frame parser"
	@echo "make bench-sim       simulation benchmark (JSON)"
	@echo "make bench-firmware  emulated-rig firmware benchmark (JSON)"
	@echo "make video-set       render the video benchmark's test clips into build/video/"
	@echo "make bench-video     video measurement accuracy and speed on them (JSON)"
	@echo "make bench-view      live view inside rig spin: keepalive pace, viewer delay, with a crowd (JSON)"

setup:
	@firmware/toolchain/provision.sh all

firmware: setup
	@$(PIO) run -s -e uno
	@firmware/toolchain/size_report.sh $(ELF)

flash: setup
	@port="$(PORT)"; [ -n "$$port" ] || port=$$($(PY) -m spinrig.host.device.ports --uno-port) || \
	  { echo "flash: no Uno found: plug it in or give PORT=/dev/ttyACM0" >&2; exit 2; }; \
	$(PIO) run -e uno -t upload --upload-port "$$port"

test: lint firmware $(TEST_DEPS)
	@$(PY) -m pytest -q --durations=15

test-quick: lint firmware $(TEST_DEPS)
	@$(PY) -m pytest -q -m "not slow"

demo: firmware emulator
	@$(PY) -m spinrig.host.cli.demo

clean:
	rm -rf .pio build

# C and C++ under clang-format: everything tracked except the generated protocol header.
CLANG_SOURCES = $(filter-out firmware/core/protocol_gen.h,$(shell git ls-files '*.c' '*.cpp' '*.h'))

lint: setup
	@$(VENV)/bin/ruff check -q .
	@$(VENV)/bin/ruff format -q --check .
	@clang-format --dry-run -Werror $(CLANG_SOURCES)

format: setup
	@$(VENV)/bin/ruff check -q --fix .
	@$(VENV)/bin/ruff format -q .
	@clang-format -i $(CLANG_SOURCES)
