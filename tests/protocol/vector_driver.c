// Runs conformance-vector commands from stdin through firmware/core/frame.c; one answer line each.
//
//   feed <hex>                          -> "<result>;<result>;...|<frames_ok> <crc> <bad> <overruns>"
//                                          results: "REQUEST <seq> <NAME> <args...>", "ESTOP",
//                                          "ERROR <CODE_NAME> <seq> <REQUEST|?>" (the NAK's
//                                          request slot; seq -1: not answered)
//   format request <seq> <NAME> <ints>  -> hex of frame_format(), or "NONE" when it returns 0
//   format ack <seq> <REQUEST> <ints>   -> hex of frame_format_ack()
//   format nak <seq> <REQUEST|?> <code> -> hex of frame_format_nak()
//   format event <seq> <EVENT> <ints>   -> hex of frame_format_event()
//   crc <hex>                           -> frame_crc16() of the bytes, four hex digits
// The test (tests/protocol/test_vectors.py) compares the answers with the vector files.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "frame.h"

#define LINE_MAX_CHARS 65536

static const char *error_name(uint8_t code) {
#define ERROR_CASE(c, name, doc) \
  case c:                        \
    return #name;
  switch (code) { PROTO_ERROR_LIST(ERROR_CASE) }
#undef ERROR_CASE
  return "?";
}

static int find_name(const char *name, int events) {
  int count = events ? PROTO_EVT_COUNT : PROTO_REQ_COUNT;
  for (int i = 0; i < count; i++) {
    const char *entry = events ? proto_events[i].name : proto_requests[i].name;
    if (strcmp(entry, name) == 0) return i;
  }
  return -1;
}

static void feed(const char *hex) {
  frame_rx_t rx;
  frame_rx_init(&rx);
  const char *sep = "";
  for (size_t i = 0; hex[i] && hex[i + 1]; i += 2) {
    unsigned byte;
    if (sscanf(hex + i, "%2x", &byte) != 1) break;
    frame_request_t req;
    uint8_t code = 0;
    int16_t seq = 0;
    frame_result_t r = frame_rx_byte(&rx, (uint8_t)byte, &req, &code, &seq);
    if (r == FRAME_NONE) continue;
    printf("%s", sep);
    sep = ";";
    if (r == FRAME_ESTOP) {
      printf("ESTOP");
    } else if (r == FRAME_ERROR) {
      printf("ERROR %s %d %s", error_name(code), seq,
             req.msg == PROTO_REQ_NONE ? "?" : proto_requests[req.msg].name);
      if (req.seq != seq) printf(" (out->seq %d)", req.seq);
    } else {
      printf("REQUEST %d %s", req.seq, proto_requests[req.msg].name);
      for (uint8_t a = 0; a < req.nargs; a++) printf(" %ld", (long)req.args[a]);
    }
  }
  printf("|%lu %lu %lu %lu\n", (unsigned long)rx.frames_ok, (unsigned long)rx.crc_errors,
         (unsigned long)rx.bad_frames, (unsigned long)rx.overruns);
}

static void format(char *args) {
  char *kind = strtok(args, " ");
  char *seq_text = strtok(NULL, " ");
  char *name = strtok(NULL, " ");
  int32_t fields[PROTO_MAX_FIELDS + 1];
  uint8_t n = 0;
  for (char *tok; (tok = strtok(NULL, " ")) != NULL && n <= PROTO_MAX_FIELDS;)
    fields[n++] = (int32_t)strtol(tok, NULL, 10);
  if (!kind || !seq_text || !name) {
    printf("BADCOMMAND\n");
    return;
  }
  uint8_t seq = (uint8_t)atoi(seq_text);
  char out[PROTO_MAX_FRAME_BYTES + 16];
  size_t len = 0;
  if (strcmp(kind, "request") == 0) {
    len = frame_format(out, sizeof out, seq, name, NULL, fields, n);
  } else if (strcmp(kind, "ack") == 0) {
    int req = find_name(name, 0);
    len = req < 0 ? 0 : frame_format_ack(out, sizeof out, seq, (uint8_t)req, fields, n);
  } else if (strcmp(kind, "nak") == 0) {
    int req = strcmp(name, "?") == 0 ? PROTO_REQ_NONE : find_name(name, 0);
    len = req < 0 || n != 1 ? 0 : frame_format_nak(out, sizeof out, seq, (uint8_t)req, (uint8_t)fields[0]);
  } else if (strcmp(kind, "event") == 0) {
    int evt = find_name(name, 1);
    len = evt < 0 ? 0 : frame_format_event(out, sizeof out, seq, (uint8_t)evt, fields, n);
  }
  if (len == 0) {
    printf("NONE\n");
    return;
  }
  if (strlen(out) != len) printf("LENGTH-MISMATCH ");
  for (size_t i = 0; i < len; i++) printf("%02X", (unsigned char)out[i]);
  printf("\n");
}

static void crc(const char *hex) {
  static char data[LINE_MAX_CHARS / 2];
  size_t n = 0;
  unsigned byte;
  for (size_t i = 0; hex[i] && hex[i + 1] && sscanf(hex + i, "%2x", &byte) == 1; i += 2)
    data[n++] = (char)byte;
  printf("%04X\n", frame_crc16(data, n));
}

int main(void) {
  static char line[LINE_MAX_CHARS];
  while (fgets(line, sizeof line, stdin)) {
    line[strcspn(line, "\r\n")] = '\0';
    if (strncmp(line, "feed ", 5) == 0)
      feed(line + 5);
    else if (strcmp(line, "feed") == 0)
      feed("");
    else if (strncmp(line, "crc ", 4) == 0)
      crc(line + 4);
    else if (strncmp(line, "format ", 7) == 0)
      format(line + 7);
    else
      printf("BADCOMMAND\n");
    fflush(stdout);
  }
  return 0;
}
