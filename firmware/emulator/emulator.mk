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

.PHONY: emulator emulator-smoke
emulator: $(EMU_BIN)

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
