// Wire framing of the spinrig protocol: line assembly, CRC, parsing and formatting (portable C).
//
// Grammar (PROTOCOL.md has the full text):   '$' <seq> ',' <NAME> { ',' <int> } '*' <CRC> '\n'
//   seq  = decimal 0..PROTO_SEQ_MAX          NAME = [A-Z][A-Z0-9_]*
//   int  = '-'? decimal digits, int32        CRC  = 4 upper-case hex digits, CRC-16/CCITT-FALSE
//   The CRC covers the bytes between '$' and '*' exclusive. '\r' before '\n' is ignored.
// Replies are "$<seq>,ACK,<REQUEST>,<fields...>*CRC" / "$<seq>,NAK,<REQUEST|?>,<code>*CRC" with the
// request's seq; events are "$<dseq>,<EVENT>,<fields...>*CRC" with the device's own counter.
// PROTO_ESTOP_BYTE is recognised anywhere, even inside a frame, and never becomes part of one.
// No dynamic memory, no stdio: this file is shared by the AVR build, native tests and the fuzzer.
#ifndef SPINRIG_FRAME_H
#define SPINRIG_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "protocol_gen.h"  // PROTO_* constants, message ids and tables, generated from spec.toml

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  FRAME_NONE = 0,    // byte consumed, nothing complete yet
  FRAME_REQUEST,     // *out holds a parsed, CRC-checked request
  FRAME_ESTOP,       // the emergency-stop byte arrived (the partial line, if any, is kept)
  FRAME_ERROR,       // a complete line was rejected: *err_code (PROTO_ERR_*) and *err_seq (-1 if unknown)
} frame_result_t;

typedef struct {
  int16_t seq;                          // 0..PROTO_SEQ_MAX
  uint8_t msg;                          // PROTO_REQ_* index into the request table
  uint8_t nargs;                        // number of integer fields
  int32_t args[PROTO_MAX_FIELDS];
} frame_request_t;

typedef struct {
  char buf[PROTO_MAX_FRAME_BYTES];
  uint8_t len;
  uint8_t discarding;                   // an overlong line is being skipped up to its '\n'
  uint32_t frames_ok, crc_errors, bad_frames, overruns;
} frame_rx_t;

void frame_rx_init(frame_rx_t *rx);

// Feed one received byte. On FRAME_ERROR, *err_code is PROTO_ERR_BAD_CRC, PROTO_ERR_BAD_FRAME,
// PROTO_ERR_UNKNOWN_MESSAGE, PROTO_ERR_BAD_ARGUMENT or PROTO_ERR_FRAME_TOO_LONG, and *err_seq the
// sequence number if it could be read (so the device can NAK it), else -1. Argument ranges are
// NOT checked here (the handler does it, with the generated tables), only count and syntax.
frame_result_t frame_rx_byte(frame_rx_t *rx, uint8_t byte, frame_request_t *out,
                             uint8_t *err_code, int16_t *err_seq);

uint16_t frame_crc16(const char *data, size_t len);   // CRC-16/CCITT-FALSE; "123456789" -> 0x29B1

// Formats "$<seq>,<name>[,<extra_name>],<fields...>*CRC\n" into out (NUL-terminated).
// extra_name may be NULL (events); replies pass "ACK"/"NAK" as name and the request name as extra.
// Returns the length written without the NUL, or 0 if it does not fit in cap.
size_t frame_format(char *out, size_t cap, uint8_t seq, const char *name, const char *extra_name,
                    const int32_t *fields, uint8_t nfields);

#ifdef __cplusplus
}
#endif
#endif
