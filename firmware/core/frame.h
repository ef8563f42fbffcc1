// Wire framing of the spinrig protocol: line assembly, CRC, parsing and formatting (portable C).
//
// Grammar (protocol/PROTOCOL.md has the full text):   '$' <seq> ',' <NAME> { ',' <int> } '*' <CRC> '\n'
//   seq  = decimal 0..PROTO_SEQ_MAX          NAME = [A-Z][A-Z0-9_]*
//   int  = '-'? decimal digits, int32        CRC  = 4 upper-case hex digits, CRC-16/CCITT-FALSE
//   Numbers have one spelling only: no '+', no leading zeros, no "-0", no empty fields.
//   The CRC covers the bytes between '$' and '*' exclusive. One '\r' right before '\n' is ignored.
//   A '$' always starts a new frame (an unfinished one is rejected as BAD_FRAME); bytes outside
//   '$'...'\n' are ignored. A line longer than PROTO_MAX_FRAME_BYTES ('$' to '\n', not counting
//   that '\r') is reported once as FRAME_TOO_LONG and skipped up to its '\n'.
// Replies are "$<seq>,ACK,<REQUEST>,<fields...>*CRC" / "$<seq>,NAK,<REQUEST|?>,<code>*CRC" with the
// request's seq; events are "$<dseq>,<EVENT>,<fields...>*CRC" with the device's own counter.
// PROTO_ESTOP_BYTE is recognised anywhere, even inside a frame, and never becomes part of one.
// No dynamic memory, no stdio: this file is shared by the AVR build, native tests and the fuzzer.
// The request/event names live in flash (protocol_gen.h); the frame_format_ack/nak/event
// functions read them from there, so the AVR build keeps no name strings in RAM.
#ifndef SPINRIG_FRAME_H
#define SPINRIG_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "protocol_gen.h"  // PROTO_* constants, message ids and tables, generated from spec.toml

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  FRAME_NONE = 0,  // byte consumed, nothing complete yet
  FRAME_REQUEST,   // *out holds a parsed, CRC-checked request
  FRAME_ESTOP,     // the emergency-stop byte arrived (the partial line, if any, is kept)
  FRAME_ERROR,     // a line was rejected: *err_code (PROTO_ERR_*) and *err_seq (-1 if unknown)
} frame_result_t;

typedef struct {
  int16_t seq;    // 0..PROTO_SEQ_MAX (on FRAME_ERROR: err_seq, maybe -1)
  uint8_t msg;    // PROTO_REQ_* index (on FRAME_ERROR: or PROTO_REQ_NONE)
  uint8_t nargs;  // number of integer fields
  uint16_t crc;   // the frame's CRC: same seq + same crc = a retransmit
  int32_t args[PROTO_MAX_FIELDS];
} frame_request_t;

typedef struct {
  char buf[PROTO_MAX_FRAME_BYTES];  // bytes after '$' (the '\r' before '\n' fits too)
  uint8_t len;
  uint8_t in_frame;    // a '$' arrived and its '\n' has not
  uint8_t discarding;  // an overlong line is being skipped up to its '\n'
  uint32_t frames_ok, crc_errors, bad_frames, overruns;
} frame_rx_t;

void frame_rx_init(frame_rx_t *rx);

// Feed one received byte. On FRAME_ERROR, *err_code is PROTO_ERR_BAD_CRC, PROTO_ERR_BAD_FRAME,
// PROTO_ERR_UNKNOWN_MESSAGE, PROTO_ERR_BAD_ARGUMENT or PROTO_ERR_FRAME_TOO_LONG, and *err_seq the
// sequence number if it could be read (so the device can NAK it), else -1; out->seq = *err_seq
// and out->msg is the request index when the name was recognised (BAD_ARGUMENT), else
// PROTO_REQ_NONE. Argument ranges are NOT checked here (frame_first_bad_arg does that, with the
// generated tables), only count and syntax. Each rejected line counts once in exactly one of
// crc_errors, bad_frames (grammar, unknown name, argument count) or overruns.
frame_result_t frame_rx_byte(frame_rx_t *rx, uint8_t byte, frame_request_t *out, uint8_t *err_code,
                             int16_t *err_seq);

// Index of the first argument outside its spec range, or -1 when all are in range. A config
// value (CFG_SET) spans int32 here: the config store checks it against the key's own range.
int8_t frame_first_bad_arg(const frame_request_t *req);

uint16_t frame_crc16(const char *data, size_t len);  // CRC-16/CCITT-FALSE; "123456789" -> 0x29B1

// All formatters write "$...*CRC\n" plus a NUL into out and return the length without the NUL,
// or 0 if it does not fit in cap, would exceed PROTO_MAX_FRAME_BYTES, or breaks the spec
// (unknown index, wrong field count). Names come from RAM in frame_format, from flash otherwise.

// "$<seq>,<name>[,<extra_name>],<fields...>*CRC\n". extra_name may be NULL (events, requests);
// replies pass "ACK"/"NAK" as name and the request name as extra.
size_t frame_format(char *out, size_t cap, uint8_t seq, const char *name, const char *extra_name,
                    const int32_t *fields, uint8_t nfields);

// "$<seq>,ACK,<REQUEST>,<fields...>": nfields must equal the request's PROTO_REPLY_NFIELDS_*.
size_t frame_format_ack(char *out, size_t cap, uint8_t seq, uint8_t req, const int32_t *fields,
                        uint8_t nfields);

// "$<seq>,NAK,<REQUEST>,<code>", or "?" for the request when req is PROTO_REQ_NONE.
size_t frame_format_nak(char *out, size_t cap, uint8_t seq, uint8_t req, uint8_t code);

// "$<dseq>,<EVENT>,<fields...>": nfields must equal the event's PROTO_EVT_NFIELDS_*.
size_t frame_format_event(char *out, size_t cap, uint8_t seq, uint8_t evt, const int32_t *fields,
                          uint8_t nfields);

#ifdef __cplusplus
}
#endif
#endif
