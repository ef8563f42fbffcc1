# Firmware: the portable core built natively with its unit tests, and the emulated-rig benchmark.
.PHONY: firmware-native bench-firmware

FW_NATIVE := build/firmware
FW_CORE_CPP := $(wildcard firmware/core/*.cpp)
FW_CORE_HDR := $(wildcard firmware/core/*.h firmware/include/*.h)
FW_TEST_CPP := $(wildcard tests/firmware/native/*.cpp)
FW_TEST_HDR := $(wildcard tests/firmware/native/*.h)
FW_NATIVE_FLAGS := -O1 -g -Wall -Wextra -Werror -fsanitize=address,undefined -fno-sanitize-recover=all \
                   -Ifirmware/core -Ifirmware/include -Itests/firmware/native

firmware-native: $(FW_NATIVE)/core_tests

$(FW_NATIVE)/core_tests: $(FW_CORE_CPP) firmware/core/frame.c $(FW_CORE_HDR) $(FW_TEST_CPP) $(FW_TEST_HDR)
	@mkdir -p $(@D)
	@gcc -std=c99 $(FW_NATIVE_FLAGS) -c firmware/core/frame.c -o $(FW_NATIVE)/frame.o
	@g++ -std=gnu++11 -fno-exceptions -fno-rtti $(FW_NATIVE_FLAGS) -o $@ $(FW_CORE_CPP) $(FW_TEST_CPP) \
	  $(FW_NATIVE)/frame.o

TEST_DEPS += firmware-native

bench-firmware: firmware emulator
	@$(PY) tests/firmware/bench_firmware.py
