# Protocol: regenerate from protocol/spec.toml, check the committed outputs, native C tests, fuzz.
.PHONY: protocol protocol-check fuzz protocol-native

PROTO_GENERATED := firmware/core/protocol_gen.h protocol/_tables.py protocol/PROTOCOL.md \
                   protocol/vectors/generated.json
PROTO_GENERATOR := protocol/spec.toml protocol/PROTOCOL.md.in $(wildcard protocol/gen/*.py) \
                   protocol/types.py protocol/crc.py
PROTO_BUILD := build/protocol
PROTO_CFLAGS := -std=c99 -O1 -g -Wall -Wextra -Wpedantic -Werror -Ifirmware/core
PROTO_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FRAME_SRC := firmware/core/frame.c firmware/core/frame.h firmware/core/protocol_gen.h
FUZZ_INPUTS ?= 1000000
FUZZ_SEED ?= 1

protocol: $(PROTO_GENERATED)

# One generator run writes all outputs (grouped target); it rewrites only files whose text changed.
$(PROTO_GENERATED) &: $(PROTO_GENERATOR)
	@$(PY) -m spinrig.protocol.gen
	@touch $(PROTO_GENERATED)

protocol-check:
	@$(PY) -m spinrig.protocol.gen --check

# Native builds of frame.c, with sanitizers: the conformance-vector driver and the fuzzer.
protocol-native: $(PROTO_BUILD)/vector_driver $(PROTO_BUILD)/fuzz_frame

$(PROTO_BUILD)/vector_driver: tests/protocol/vector_driver.c $(FRAME_SRC)
	@mkdir -p $(@D)
	gcc $(PROTO_CFLAGS) $(PROTO_SAN) -o $@ tests/protocol/vector_driver.c firmware/core/frame.c

$(PROTO_BUILD)/fuzz_frame: tests/protocol/fuzz_frame.c $(FRAME_SRC)
	@mkdir -p $(@D)
	gcc $(PROTO_CFLAGS) $(PROTO_SAN) -O2 -o $@ tests/protocol/fuzz_frame.c firmware/core/frame.c

fuzz: $(PROTO_BUILD)/fuzz_frame
	@$(PROTO_BUILD)/fuzz_frame $(FUZZ_INPUTS) $(FUZZ_SEED)


TEST_DEPS += protocol-native
