// Wire framing of the spinrig protocol: byte-at-a-time line assembler, strict parser, formatter.
#define PROTO_GEN_TABLES  // the flash tables of protocol_gen.h are defined in this file only
#include "frame.h"

#include <string.h>

// Bytes kept after '$': the body ('$' and '\n' excluded) plus one optional '\r'.
#define BODY_MAX (PROTO_MAX_FRAME_BYTES - 2)
#define LINE_CAP (PROTO_MAX_FRAME_BYTES - 1)
#define CRC_SUFFIX 5  // '*' and four hex digits

#ifdef __GNUC__
#define NOINLINE __attribute__((noinline))  // reject() is called from six places: ~200 bytes of AVR flash
#else
#define NOINLINE
#endif

uint16_t frame_crc16(const char *data, size_t len) {
  // CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xorout), table-free:
  //   x = (crc >> 8) ^ byte;  x ^= x >> 4;  crc = (crc << 8) ^ (x << 12) ^ (x << 5) ^ x
  // 0x1021 = x^12 + x^5 + 1, so one byte step is three shifted copies of x; the top nibble of
  // x is folded in once (x ^= x >> 4) because x << 12 feeds back into the bits x covers.
  uint16_t crc = 0xFFFF;
  for (size_t i = 0; i < len; i++) {
    uint8_t x = (uint8_t)((crc >> 8) ^ (uint8_t)data[i]);
    x ^= x >> 4;
    crc = (uint16_t)((crc << 8) ^ ((uint16_t)x << 12) ^ ((uint16_t)x << 5) ^ x);
  }
  return crc;
}

void frame_rx_init(frame_rx_t *rx) {
  memset(rx, 0, sizeof *rx);
}

static uint8_t is_digit(char c) {
  return c >= '0' && c <= '9';
}

static int8_t hex_value(char c) {
  if (is_digit(c)) return (int8_t)(c - '0');
  if (c >= 'A' && c <= 'F') return (int8_t)(c - 'A' + 10);
  return -1;  // lower case is not part of the grammar
}

// Parses s[0..n) as a canonical int32 ("0", "-7", "2147483647"; not "", "+1", "01", "-0").
static uint8_t parse_int32(const char *s, uint8_t n, int32_t *out) {
  uint8_t i = 0, neg = 0;
  if (n > 0 && s[0] == '-') neg = i = 1;
  if (i == n || (s[i] == '0' && (neg || n - i > 1))) return 0;
  uint32_t v = 0;
  for (; i < n; i++) {
    if (!is_digit(s[i])) return 0;
    uint8_t d = (uint8_t)(s[i] - '0');
    // v * 10 + d must stay <= 2147483647 (or 2147483648 when negative): no division on the AVR.
    if (v > 214748364UL || (v == 214748364UL && d > 7 + neg)) return 0;
    v = v * 10 + d;
  }
  *out = neg ? (int32_t) - (int32_t)(v - 1) - 1 : (int32_t)v;  // -(2^31) without overflow
  return 1;
}

// Length of the token starting at s (up to ',' or end).
static uint8_t token_len(const char *s, uint8_t n) {
  uint8_t i = 0;
  while (i < n && s[i] != ',') i++;
  return i;
}

// Sequence number at the start of the body ("<seq>,"), or -1: lets the device NAK bad frames.
static int16_t leading_seq(const char *s, uint8_t n) {
  uint8_t len = token_len(s, n);
  int32_t seq;
  if (len == n || s[0] == '-' || !parse_int32(s, len, &seq) || seq > PROTO_SEQ_MAX) return -1;
  return (int16_t)seq;
}

static uint8_t find_request(const char *name, uint8_t len) {
  if (len > PROTO_NAME_MAX) return PROTO_REQ_NONE;
  for (uint8_t r = 0; r < PROTO_REQ_COUNT; r++) {
    const char *entry = proto_requests[r].name;
    uint8_t i = 0;
    while (i < len && (char)PROTO_PGM_READ_BYTE(entry + i) == name[i]) i++;
    if (i == len && PROTO_PGM_READ_BYTE(entry + len) == '\0') return r;
  }
  return PROTO_REQ_NONE;
}

static uint8_t valid_name(const char *s, uint8_t n) {
  if (n == 0 || s[0] < 'A' || s[0] > 'Z') return 0;
  for (uint8_t i = 1; i < n; i++) {
    char c = s[i];
    if (!((c >= 'A' && c <= 'Z') || is_digit(c) || c == '_')) return 0;
  }
  return 1;
}

// Replies travel device -> host only, but the grammar is the same in both directions.
static uint8_t is_reply_name(const char *s, uint8_t n) {
  return n == 3 &&
         ((s[0] == 'A' && s[1] == 'C' && s[2] == 'K') || (s[0] == 'N' && s[1] == 'A' && s[2] == 'K'));
}

// Parses "<seq>,<NAME>[,<REQUEST|?>]{,<int>}" into out; returns 0 (grammar ok), or a PROTO_ERR_* code.
static uint8_t parse_body(const char *s, uint8_t n, frame_request_t *out) {
  int16_t seq = leading_seq(s, n);
  if (seq < 0) return PROTO_ERR_BAD_FRAME;
  out->seq = seq;
  uint8_t i = (uint8_t)(token_len(s, n) + 1);
  uint8_t name_len = token_len(s + i, (uint8_t)(n - i));
  if (!valid_name(s + i, name_len)) return PROTO_ERR_BAD_FRAME;
  const char *name = s + i;
  i = (uint8_t)(i + name_len);
  if (is_reply_name(name, name_len)) {  // "ACK,<REQUEST|?>" / "NAK,<REQUEST|?>": grammar only
    if (i == n) return PROTO_ERR_BAD_FRAME;
    uint8_t len = token_len(s + i + 1, (uint8_t)(n - i - 1));
    if (!valid_name(s + i + 1, len) && !(len == 1 && s[i + 1] == '?')) return PROTO_ERR_BAD_FRAME;
    i = (uint8_t)(i + 1 + len);
  }
  out->nargs = 0;
  while (i < n) {  // s[i] == ','
    i++;
    uint8_t len = token_len(s + i, (uint8_t)(n - i));
    int32_t value;
    if (out->nargs == PROTO_MAX_FIELDS || !parse_int32(s + i, len, &value)) return PROTO_ERR_BAD_FRAME;
    out->args[out->nargs++] = value;
    i = (uint8_t)(i + len);
  }
  out->msg = find_request(name, name_len);
  if (out->msg == PROTO_REQ_NONE) return PROTO_ERR_UNKNOWN_MESSAGE;
  if (out->nargs != proto_req_nargs(out->msg)) return PROTO_ERR_BAD_ARGUMENT;
  return 0;
}

NOINLINE static frame_result_t reject(frame_rx_t *rx, uint8_t code, frame_request_t *out, uint8_t *err_code,
                                      int16_t *err_seq) {
  if (code == PROTO_ERR_BAD_CRC)
    rx->crc_errors++;
  else if (code == PROTO_ERR_FRAME_TOO_LONG)
    rx->overruns++;
  else
    rx->bad_frames++;
  if (code != PROTO_ERR_BAD_ARGUMENT) out->msg = PROTO_REQ_NONE;
  out->seq = leading_seq(rx->buf, rx->len);
  *err_code = code;
  *err_seq = out->seq;
  return FRAME_ERROR;
}

static frame_result_t end_of_line(frame_rx_t *rx, frame_request_t *out, uint8_t *err_code, int16_t *err_seq) {
  uint8_t n = rx->len;
  if (n > 0 && rx->buf[n - 1] == '\r') n--;
  rx->len = n;  // leading_seq in reject() must not see the '\r'
  if (n > BODY_MAX) return reject(rx, PROTO_ERR_FRAME_TOO_LONG, out, err_code, err_seq);
  if (n < CRC_SUFFIX || rx->buf[n - CRC_SUFFIX] != '*')
    return reject(rx, PROTO_ERR_BAD_FRAME, out, err_code, err_seq);
  uint16_t given = 0;
  for (uint8_t i = (uint8_t)(n - 4); i < n; i++) {
    int8_t h = hex_value(rx->buf[i]);
    if (h < 0) return reject(rx, PROTO_ERR_BAD_FRAME, out, err_code, err_seq);
    given = (uint16_t)((given << 4) | (uint8_t)h);
  }
  n = (uint8_t)(n - CRC_SUFFIX);
  if (frame_crc16(rx->buf, n) != given) return reject(rx, PROTO_ERR_BAD_CRC, out, err_code, err_seq);
  uint8_t code = parse_body(rx->buf, n, out);
  if (code) return reject(rx, code, out, err_code, err_seq);
  out->crc = given;
  rx->frames_ok++;
  return FRAME_REQUEST;
}

frame_result_t frame_rx_byte(frame_rx_t *rx, uint8_t byte, frame_request_t *out, uint8_t *err_code,
                             int16_t *err_seq) {
  if (byte == PROTO_ESTOP_BYTE) return FRAME_ESTOP;  // never part of a line; assembly goes on
  if (rx->discarding) {
    if (byte == '\n') rx->discarding = 0;
    return FRAME_NONE;
  }
  if (byte == '$') {
    frame_result_t result = FRAME_NONE;
    if (rx->in_frame) result = reject(rx, PROTO_ERR_BAD_FRAME, out, err_code, err_seq);
    rx->in_frame = 1;
    rx->len = 0;
    return result;
  }
  if (!rx->in_frame) return FRAME_NONE;  // noise between frames
  if (byte == '\n') {
    rx->in_frame = 0;
    return end_of_line(rx, out, err_code, err_seq);
  }
  if (rx->len == LINE_CAP) {
    rx->in_frame = 0;
    rx->discarding = 1;
    return reject(rx, PROTO_ERR_FRAME_TOO_LONG, out, err_code, err_seq);
  }
  rx->buf[rx->len++] = (char)byte;
  return FRAME_NONE;
}

int8_t frame_first_bad_arg(const frame_request_t *req) {
  for (uint8_t i = 0; i < req->nargs; i++) {
    proto_range_t r = proto_req_arg_range(req->msg, i);
    if (req->args[i] < r.min || req->args[i] > r.max) return (int8_t)i;
  }
  return -1;
}

// ---- formatting

static const char ACK_NAME[] PROTO_PGM = "ACK";
static const char NAK_NAME[] PROTO_PGM = "NAK";
static const char NO_NAME[] PROTO_PGM = "?";

typedef struct {
  char *out;
  uint8_t cap;  // usable bytes, the NUL excluded (never more than PROTO_MAX_FRAME_BYTES)
  uint8_t len;
  uint8_t ok;
} writer_t;

static void put(writer_t *w, char c) {
  if (w->len < w->cap)
    w->out[w->len++] = c;
  else
    w->ok = 0;
}

// A NUL-terminated name of at most PROTO_NAME_MAX characters, in flash or in RAM.
static void put_name(writer_t *w, const char *name, uint8_t in_flash) {
  put(w, ',');
  for (uint8_t i = 0; i <= PROTO_NAME_MAX; i++) {
    char c = in_flash ? (char)PROTO_PGM_READ_BYTE(name + i) : name[i];
    if (c == '\0') return;
    put(w, c);
  }
  w->ok = 0;  // longer than any name of the spec
}

static void put_int(writer_t *w, int32_t v) {
  char digits[10];
  uint8_t n = 0;
  uint32_t u = (uint32_t)v;
  if (v < 0) {
    put(w, '-');
    u = 0u - u;  // magnitude, also for -(2^31)
  }
  do {
    digits[n++] = (char)('0' + u % 10);
    u /= 10;
  } while (u);
  while (n) put(w, digits[--n]);
}

// "$<seq>,<name>[,<extra>]{,<field>}*CRC\n" and a NUL; names in flash when *_flash is set.
static size_t format(char *out, size_t cap, uint8_t seq, const char *name, uint8_t name_flash,
                     const char *extra, uint8_t extra_flash, const int32_t *fields, uint8_t nfields) {
  if (cap == 0) return 0;
  writer_t w = {out, (uint8_t)(cap - 1 < PROTO_MAX_FRAME_BYTES ? cap - 1 : PROTO_MAX_FRAME_BYTES), 0, 1};
  put(&w, '$');
  put_int(&w, seq);
  put_name(&w, name, name_flash);
  if (extra) put_name(&w, extra, extra_flash);
  for (uint8_t i = 0; i < nfields; i++) {
    put(&w, ',');
    put_int(&w, fields[i]);
  }
  uint16_t crc = w.ok ? frame_crc16(out + 1, (size_t)(w.len - 1)) : 0;
  put(&w, '*');
  for (int8_t shift = 12; shift >= 0; shift -= 4) {
    uint8_t d = (uint8_t)((crc >> shift) & 0xF);
    put(&w, (char)(d < 10 ? '0' + d : 'A' + d - 10));
  }
  put(&w, '\n');
  if (!w.ok) w.len = 0;
  out[w.len] = '\0';
  return w.len;
}

static size_t refuse(char *out, size_t cap) {  // the message breaks the spec: nothing to send
  if (cap) out[0] = '\0';
  return 0;
}

size_t frame_format(char *out, size_t cap, uint8_t seq, const char *name, const char *extra_name,
                    const int32_t *fields, uint8_t nfields) {
  return format(out, cap, seq, name, 0, extra_name, 0, fields, nfields);
}

size_t frame_format_ack(char *out, size_t cap, uint8_t seq, uint8_t req, const int32_t *fields,
                        uint8_t nfields) {
  if (req >= PROTO_REQ_COUNT || nfields != proto_req_nreply(req)) return refuse(out, cap);
  return format(out, cap, seq, ACK_NAME, 1, proto_requests[req].name, 1, fields, nfields);
}

size_t frame_format_nak(char *out, size_t cap, uint8_t seq, uint8_t req, uint8_t code) {
  int32_t field = code;
  if (req >= PROTO_REQ_COUNT && req != PROTO_REQ_NONE) return refuse(out, cap);
  return format(out, cap, seq, NAK_NAME, 1, req == PROTO_REQ_NONE ? NO_NAME : proto_requests[req].name, 1,
                &field, 1);
}

size_t frame_format_event(char *out, size_t cap, uint8_t seq, uint8_t evt, const int32_t *fields,
                          uint8_t nfields) {
  if (evt >= PROTO_EVT_COUNT || nfields != proto_evt_nfields(evt)) return refuse(out, cap);
  return format(out, cap, seq, proto_events[evt].name, 1, 0, 0, fields, nfields);
}
