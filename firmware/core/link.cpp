// The core's serial link: frames in, replies out (cached, so a retransmit is answered without
// running the request again), events and telemetry out without blocking the loop.
//
// Transmit policy: replies and events must go out, telemetry may not. The board's TX queue
// (RIG_UART_TX_SIZE) is sized so that TEL, sent only while RIG_TX_RESERVE bytes stay free after
// it, never keeps a reply or an event waiting. The wait loop in send() is a backstop only, and a
// bounded one: the transmit interrupt frees a byte every 87 µs, so a frame (at most 128 bytes)
// waits at most 11 ms, far inside the watchdog's 120 ms; the E-stop byte still gets through the
// receive ring meanwhile (uart.cpp) and acts as soon as the wait ends.
#include "link.h"

#include "commands.h"
#include "core.h"
#include "fw_defaults.h"
#include "hal.h"

#define LINE_CAP (PROTO_MAX_FRAME_BYTES + 1)
#define HELD_EVENTS PROTO_HELD_EVENTS  // the spec's constant
#define HELD_FIELDS 5

namespace {

struct Reply {  // the last reply: resent as is for a request with the same seq and CRC
  uint8_t valid, seq, req, code, nfields;
  uint16_t crc;
  int32_t fields[PROTO_MAX_FIELDS];
};

struct HeldEvent {
  uint8_t evt, nfields;
  int32_t fields[HELD_FIELDS];
};

struct Deferred {  // a request whose reply comes later (CFG_SAVE)
  uint8_t valid, seq, req;
  uint16_t crc;
};

frame_rx_t rx;
Reply last_reply;
Deferred deferred;
HeldEvent held[HELD_EVENTS];
uint8_t held_count;
uint8_t holding;
uint8_t event_seq;
uint16_t tel_period_ms;
uint32_t tel_last_ms;
uint32_t naks;

void send(const char *line, uint8_t len) {
  if (!len) return;
  while (hal_tx_room() < len) {
  }
  hal_tx_write(line, len);
}

void send_reply(const Reply &r) {
  char line[LINE_CAP];
  size_t len = r.code ? frame_format_nak(line, sizeof line, r.seq, r.req, r.code)
                      : frame_format_ack(line, sizeof line, r.seq, r.req, r.fields, r.nfields);
  if (r.code) naks++;
  send(line, (uint8_t)len);
}

void send_event(uint8_t evt, const int32_t *fields, uint8_t nfields) {
  char line[LINE_CAP];
  send(line, (uint8_t)frame_format_event(line, sizeof line, event_seq++, evt, fields, nfields));
}

void finish(Reply &r, uint8_t code) {
  r.code = code;
  r.nfields = code ? 0 : proto_req_nreply(r.req);
  r.valid = 1;
  last_reply = r;
  send_reply(r);
}

void release_events() {
  holding = 0;
  for (uint8_t i = 0; i < held_count; i++) send_event(held[i].evt, held[i].fields, held[i].nfields);
  held_count = 0;
}

void run_request(const frame_request_t &req, uint32_t now_ms, uint32_t now_us) {
  rig.frame_received(now_us);
  bool same_as_last = last_reply.valid && last_reply.seq == req.seq && last_reply.crc == req.crc;
  if (same_as_last) return send_reply(last_reply);
  if (deferred.valid && deferred.seq == req.seq && deferred.crc == req.crc) return;  // still busy
  Reply r;
  r.seq = (uint8_t)req.seq;
  r.crc = req.crc;
  r.req = req.msg;
  holding = 1;
  uint8_t code = command_run(&req, now_ms, r.fields);
  if (code == COMMAND_DEFERRED) {
    deferred.valid = 1;
    deferred.seq = r.seq;
    deferred.req = r.req;
    deferred.crc = r.crc;
  } else {
    finish(r, code);
  }
  release_events();
}

}  // namespace

void link_init(uint16_t tel_ms, uint32_t now_ms) {
  frame_rx_init(&rx);
  last_reply.valid = deferred.valid = 0;
  held_count = holding = 0;
  event_seq = 0;
  naks = 0;
  tel_period_ms = tel_ms;
  tel_last_ms = now_ms;
}

void link_rx_byte(uint8_t byte, uint32_t now_ms, uint32_t now_us) {
  frame_request_t req;
  uint8_t code;
  int16_t seq;
  switch (frame_rx_byte(&rx, byte, &req, &code, &seq)) {
    case FRAME_ESTOP:
      rig.estop(now_ms);
      break;
    case FRAME_REQUEST:
      run_request(req, now_ms, now_us);
      break;
    case FRAME_ERROR:
      if (seq >= 0) {
        Reply r;
        r.seq = (uint8_t)seq;
        r.req = req.msg;
        r.code = code;
        send_reply(r);
      }
      break;
    case FRAME_NONE:
      break;
  }
}

void link_poll(uint32_t now_ms) {
  // A host silent for a lease is gone: a frame that looks like its last one is a new request.
  if (rig.link_lapsed()) last_reply.valid = 0;
  if (deferred.valid) {
    Reply r;
    uint8_t code = command_poll(r.fields);
    if (code != COMMAND_DEFERRED) {
      deferred.valid = 0;
      r.seq = deferred.seq;
      r.req = deferred.req;
      r.crc = deferred.crc;
      finish(r, code);
    }
  }
  if (tel_period_ms && now_ms - tel_last_ms >= tel_period_ms) {
    tel_last_ms = now_ms;
    int32_t fields[PROTO_REC_STATUS_NFIELDS];
    rig.status(fields);
    char line[LINE_CAP];
    uint8_t len = (uint8_t)frame_format_event(line, sizeof line, event_seq, PROTO_EVT_TEL, fields,
                                              PROTO_REC_STATUS_NFIELDS);
    if (len && hal_tx_room() >= (uint16_t)(len + RIG_TX_RESERVE)) {  // else skipped: it is only telemetry
      event_seq++;
      hal_tx_write(line, len);
    }
  }
}

void link_event(uint8_t evt, const int32_t *fields, uint8_t nfields) {
  if (!holding || held_count == HELD_EVENTS || nfields > HELD_FIELDS) return send_event(evt, fields, nfields);
  HeldEvent &e = held[held_count++];
  e.evt = evt;
  e.nfields = nfields;
  for (uint8_t i = 0; i < nfields; i++) e.fields[i] = fields[i];
}

void link_send_boot(void) {
  int32_t fields[PROTO_REC_HELLO_NFIELDS];
  command_hello(fields);
  send_event(PROTO_EVT_BOOT, fields, PROTO_REC_HELLO_NFIELDS);
}

void link_set_tel_period(uint16_t ms) {
  tel_period_ms = ms;
}
const frame_rx_t *link_rx_counters(void) {
  return &rx;
}
uint32_t link_naks(void) {
  return naks;
}
