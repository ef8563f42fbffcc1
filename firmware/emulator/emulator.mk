# Emulated rig: `make emulator` builds the simavr harness build/emulator/rig-emulator
# (command line and control channel: firmware/emulator/README.md); `make emulator-smoke`
# boots the firmware image in it for a moment of simulated time and prints its status.
EMU_DIR  := firmware/emulator
EMU_BIN  := build/emulator/rig-emulator
EMU_SRCS := $(sort $(wildcard $(EMU_DIR)/*.c))
EMU_HDRS := $(sort $(wildcard $(EMU_DIR)/*.h))
# recursive (=): pkg-config runs only when the harness is built, i.e. after provisioning
EMU_CFLAGS = -std=gnu11 -D_GNU_SOURCE -O2 -g -Wall -Wextra $(shell pkg-config --cflags simavr simavrparts)
EMU_LIBS   = -Wl,--as-needed $(shell pkg-config --libs simavr simavrparts) -lelf -lm

# The Uno's bootloader for `rig-emulator --bootloader`: the stock optiboot 4.4 source that
# arduino-core-avr ships, built with its own flags. Debian's avr-gcc makes it 532 bytes, more
# than the Uno's 512-byte boot section, so it goes in a 1 KB one (0x7C00; the Uno's is at
# 0x7E00); its version word stays at the end of flash.
OPTIBOOT_SRC := /usr/share/arduino/hardware/arduino/avr/bootloaders/optiboot
OPTIBOOT_HEX := build/emulator/optiboot_atmega328.hex
OPTIBOOT_CFLAGS := -Os -fno-inline-small-functions -fno-split-wide-types -mshort-calls -mmcu=atmega328p \
  -DF_CPU=16000000L -DLED_START_FLASHES=3 -DBAUD_RATE=115200 \
  -Wl,--section-start=.text=0x7c00 -Wl,--section-start=.version=0x7ffe \
  -Wl,--relax -Wl,--gc-sections -nostartfiles -nostdlib

.PHONY: emulator emulator-smoke
emulator: $(EMU_BIN) $(OPTIBOOT_HEX)

$(OPTIBOOT_HEX): $(EMU_DIR)/emulator.mk | setup
	@mkdir -p $(@D)
	@avr-gcc $(OPTIBOOT_CFLAGS) -I$(OPTIBOOT_SRC) -o $(@:.hex=.elf) $(OPTIBOOT_SRC)/optiboot.c
	@avr-objcopy -j .text -j .data -j .version --set-section-flags .version=alloc,load -O ihex $(@:.hex=.elf) $@
	@sed -i "/^:04000003/d" $@     # the start-address record: simavr's reader warns about it
	@echo "bootloader: $@ (optiboot $$(avr-size -A $(@:.hex=.elf) | awk '/^.text/ {print $$2}') bytes at 0x7C00)"

$(EMU_BIN): $(EMU_SRCS) $(EMU_HDRS) $(EMU_DIR)/emulator.mk | setup
	@mkdir -p $(@D)
	@$(CC) $(EMU_CFLAGS) -o $@ $(EMU_SRCS) $(EMU_LIBS)
	@echo "emulator: $@"

emulator-smoke: emulator firmware
	@printf 'wait 0.5\nstatus\nquit\n' | $(EMU_BIN) --elf $(ELF) --speed 0 | $(PY) -c \
	  'import json, sys; s = [json.loads(l) for l in sys.stdin][2]; \
	   print("emulator-smoke: t=%.3f s state=%s uart tx=%d bytes motors a/b %s/%s" % (s["t"], \
	   s["state"], s["uart"]["tx"], s["motors"]["a"]["dir"], s["motors"]["b"]["dir"]))'

TEST_DEPS += emulator
