// Seeded mutation fuzzer of frame.c's receiver and formatter (built with ASan + UBSan by `make fuzz`).
//
//   fuzz_frame [inputs] [seed]     prints one line: inputs, time, bytes, accepted/rejected counts
//
// Inputs are valid request/reply/event frames from the generated tables, mutated (bit flips,
// byte edits, inserts, deletes, splices, truncation, long runs, CRLF, E-stop bytes), joined with
// junk, or plain random bytes. The receiver keeps its state across 64 inputs, so lines also span
// input boundaries. Oracles, checked independently of frame.c:
//   - an accepted request is exactly the line since the last '$': '*' + 4 hex digits whose value
//     is the bit-wise CRC-16/CCITT-FALSE of the body, and the body is the canonical spelling of
//     the parsed seq, name and arguments (so nothing with a bad CRC is ever accepted);
//   - every unmutated valid request is accepted with its own seq and arguments;
//   - every completed or rejected line counts in exactly one counter;
//   - formatted frames are never longer than PROTO_MAX_FRAME_BYTES and carry a correct CRC.
// Any failure prints the input in hex and exits 1; sanitizer reports abort the run.
#define _POSIX_C_SOURCE 199309L  // clock_gettime
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "frame.h"

#define INPUT_MAX 1024
#define SESSION_INPUTS 64

static uint64_t rng_state;

static uint32_t rnd(void) {  // xorshift64*
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return (uint32_t)((rng_state * 2685821657736338717ULL) >> 32);
}

static uint32_t below(uint32_t n) {
  return n ? rnd() % n : 0;
}

static uint16_t crc_bitwise(const uint8_t *p, size_t n) {  // the textbook form, not frame.c's
  uint16_t crc = 0xFFFF;
  for (size_t i = 0; i < n; i++) {
    crc ^= (uint16_t)(p[i] << 8);
    for (int b = 0; b < 8; b++) crc = (uint16_t)(crc & 0x8000 ? (crc << 1) ^ 0x1021 : crc << 1);
  }
  return crc;
}

static int32_t random_value(proto_range_t r) {
  switch (below(6)) {
    case 0:
      return r.min;
    case 1:
      return r.max;
    case 2:
      return (int32_t)rnd();
    case 3:
      return below(2) ? INT32_MAX : INT32_MIN;
    default:
      return (int32_t)((int64_t)r.min + (int64_t)(rnd() % ((uint64_t)((int64_t)r.max - r.min) + 1)));
  }
}

// A valid frame into out; returns its length. *req_out describes it when it is a request.
static size_t valid_frame(char *out, size_t cap, frame_request_t *req_out, int *is_request) {
  int32_t fields[PROTO_MAX_FIELDS];
  uint8_t seq = (uint8_t)below(PROTO_SEQ_MAX + 1);
  uint32_t kind = below(8);
  *is_request = 0;
  if (kind < 5) {  // requests are what the device parses: most inputs start as one
    uint8_t r = (uint8_t)below(PROTO_REQ_COUNT);
    uint8_t n = proto_req_nargs(r);
    for (uint8_t i = 0; i < n; i++) fields[i] = random_value(proto_req_arg_range(r, i));
    size_t len = frame_format(out, cap, seq, proto_requests[r].name, NULL, fields, n);
    if (len) {
      *is_request = 1;
      req_out->seq = seq;
      req_out->msg = r;
      req_out->nargs = n;
      memcpy(req_out->args, fields, sizeof fields);
    }
    return len;
  }
  proto_range_t any = {INT32_MIN, INT32_MAX};
  if (kind == 5) {
    uint8_t r = (uint8_t)below(PROTO_REQ_COUNT);
    uint8_t n = proto_req_nreply(r);
    for (uint8_t i = 0; i < n; i++) fields[i] = below(4) ? (int32_t)below(1000) : random_value(any);
    return frame_format_ack(out, cap, seq, r, fields, n);
  }
  if (kind == 6)
    return frame_format_nak(out, cap, seq, below(4) ? (uint8_t)below(PROTO_REQ_COUNT) : PROTO_REQ_NONE,
                            (uint8_t)(1 + below(PROTO_ERR_COUNT)));
  uint8_t e = (uint8_t)below(PROTO_EVT_COUNT);
  uint8_t n = proto_evt_nfields(e);
  for (uint8_t i = 0; i < n; i++) fields[i] = random_value(any);
  return frame_format_event(out, cap, seq, e, fields, n);
}

static const char SPECIAL[] = {'$', '\n', '\r', '*', ',', '-', '0', '9', 'A', 'F', '?', PROTO_ESTOP_BYTE, 0};

static size_t insert(uint8_t *buf, size_t len, size_t at, const uint8_t *src, size_t n) {
  if (len + n > INPUT_MAX) n = INPUT_MAX - len;
  memmove(buf + at + n, buf + at, len - at);
  memcpy(buf + at, src, n);
  return len + n;
}

static size_t mutate(uint8_t *buf, size_t len) {
  uint8_t tmp[PROTO_MAX_FRAME_BYTES * 3];
  frame_request_t ignored;
  int is_request;
  size_t at = below((uint32_t)len + 1);
  switch (below(10)) {
    case 0:
      if (len) buf[below((uint32_t)len)] ^= (uint8_t)(1u << below(8));
      break;
    case 1:
      if (len) buf[below((uint32_t)len)] = (uint8_t)SPECIAL[below(sizeof SPECIAL)];
      break;
    case 2:
      if (len) buf[below((uint32_t)len)] = (uint8_t)rnd();
      break;
    case 3: {
      uint8_t b = below(2) ? (uint8_t)SPECIAL[below(sizeof SPECIAL)] : (uint8_t)rnd();
      len = insert(buf, len, at, &b, 1);
      break;
    }
    case 4:
      if (at < len) {
        memmove(buf + at, buf + at + 1, len - at - 1);
        len--;
      }
      break;
    case 5:
      len = at;
      break;   // truncate
    case 6: {  // splice in another frame, or part of one
      size_t n = valid_frame((char *)tmp, sizeof tmp, &ignored, &is_request);
      size_t from = below((uint32_t)n + 1);
      len = insert(buf, len, at, tmp + from, n - from);
      break;
    }
    case 7: {  // a long run, often longer than a frame
      size_t n = 40 + below(PROTO_MAX_FRAME_BYTES * 2);
      uint8_t fill = (uint8_t)(below(2) ? '0' + below(10) : 'A' + below(26));
      memset(tmp, fill, n > sizeof tmp ? sizeof tmp : n);
      len = insert(buf, len, at, tmp, n > sizeof tmp ? sizeof tmp : n);
      break;
    }
    case 8: {  // CRLF
      for (size_t i = 0; i < len; i++) {
        if (buf[i] == '\n') {
          uint8_t cr = '\r';
          len = insert(buf, len, i, &cr, 1);
          i++;
        }
      }
      break;
    }
    default: {
      uint8_t e = PROTO_ESTOP_BYTE;
      len = insert(buf, len, at, &e, 1);
    }
  }
  return len;
}

// Rewrites the CRC of every "$...*XXXX" in buf to match its body (E-stop bytes left out, as the
// receiver does), so that mutations reach the grammar checks behind the CRC.
static void fix_crcs(uint8_t *buf, size_t len) {
  for (size_t start = 0; start < len; start++) {
    if (buf[start] != '$') continue;
    uint8_t body[INPUT_MAX];
    size_t n = 0, i = start + 1;
    for (; i < len && buf[i] != '*' && buf[i] != '$' && buf[i] != '\n'; i++) {
      if (buf[i] != PROTO_ESTOP_BYTE) body[n++] = buf[i];
    }
    if (i + 4 >= len || buf[i] != '*') continue;
    uint16_t crc = crc_bitwise(body, n);
    for (int k = 0; k < 4; k++) {
      uint8_t d = (uint8_t)((crc >> (12 - 4 * k)) & 0xF);
      buf[i + 1 + k] = (uint8_t)(d < 10 ? '0' + d : 'A' + d - 10);
    }
  }
}

// Canonical body of a parsed request, spelt independently of frame.c's formatter.
static int canonical_body(const frame_request_t *req, char *out, size_t cap) {
  int n = snprintf(out, cap, "%d,%s", req->seq, proto_requests[req->msg].name);
  for (uint8_t i = 0; i < req->nargs && n > 0 && (size_t)n < cap; i++) {
    n += snprintf(out + n, cap - (size_t)n, ",%ld", (long)req->args[i]);
  }
  return n;
}

static void fail(const char *why, const uint8_t *input, size_t len, uint64_t index) {
  printf("fuzz_frame: FAIL at input %llu: %s\n  input: ", (unsigned long long)index, why);
  for (size_t i = 0; i < len; i++) printf("%02X", input[i]);
  printf("\n");
  exit(1);
}

static int hex4(const uint8_t *p, uint16_t *out) {
  uint16_t v = 0;
  for (int i = 0; i < 4; i++) {
    uint8_t c = p[i];
    if (c >= '0' && c <= '9')
      v = (uint16_t)(v << 4 | (c - '0'));
    else if (c >= 'A' && c <= 'F')
      v = (uint16_t)(v << 4 | (c - 'A' + 10));
    else
      return 0;
  }
  *out = v;
  return 1;
}

int main(int argc, char **argv) {
  uint64_t inputs = argc > 1 ? strtoull(argv[1], NULL, 10) : 1000000;
  uint64_t seed = argc > 2 ? strtoull(argv[2], NULL, 10) : 1;
  rng_state = seed * 0x9E3779B97F4A7C15ULL + 1;
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);

  static uint8_t input[INPUT_MAX];
  uint8_t line[INPUT_MAX * 2];  // bytes since the last '$' (E-stop bytes left out)
  size_t line_len = 0;
  frame_rx_t rx;
  uint64_t bytes = 0, accepted = 0, rejected = 0, estops = 0, formatted = 0;
  uint64_t clean_total = 0, clean_ok = 0;
  uint64_t by_code[256] = {0};

  for (uint64_t index = 0; index < inputs; index++) {
    if (index % SESSION_INPUTS == 0) {
      frame_rx_init(&rx);
      line_len = 0;
    }
    frame_request_t expected;
    int clean = 0, is_request = 0;
    size_t len = 0;
    uint32_t shape = below(20);
    if (shape == 0) {  // random bytes
      len = below(INPUT_MAX);
      for (size_t i = 0; i < len; i++) input[i] = (uint8_t)rnd();
    } else {
      uint32_t frames = 1 + (shape == 1 ? below(6) : 0);
      for (uint32_t f = 0; f < frames && len + PROTO_MAX_FRAME_BYTES + 8 < INPUT_MAX; f++) {
        if (below(4) == 0) {
          static const char junk[] = "# boot\r\n";
          len = insert(input, len, len, (const uint8_t *)junk, below(sizeof junk));
        }
        len += valid_frame((char *)input + len, INPUT_MAX - len, &expected, &is_request);
        formatted++;
      }
      // A clean single request must come out unchanged: mutate all others.
      clean = frames == 1 && is_request && below(8) == 0;
      if (!clean) {
        for (uint32_t m = 1 + below(4); m > 0; m--) len = mutate(input, len);
        if (below(2)) fix_crcs(input, len);
      } else {
        frame_rx_init(&rx);  // nothing half-assembled in front of it
        line_len = 0;
      }
    }
    bytes += len;
    uint32_t ok_before = rx.frames_ok,
             counted_before = rx.frames_ok + rx.crc_errors + rx.bad_frames + rx.overruns;
    uint64_t results = 0;
    int clean_seen = 0;
    for (size_t i = 0; i < len; i++) {
      uint8_t b = input[i];
      frame_request_t req;
      uint8_t code = 0;
      int16_t err_seq = 0;
      frame_result_t r = frame_rx_byte(&rx, b, &req, &code, &err_seq);
      if (b != PROTO_ESTOP_BYTE) {
        if (b == '$')
          line_len = 0;
        else if (line_len < sizeof line)
          line[line_len++] = b;
      }
      if (r == FRAME_ESTOP) {
        estops++;
        if (b != PROTO_ESTOP_BYTE) fail("FRAME_ESTOP for another byte", input, len, index);
        continue;
      }
      if (r == FRAME_ERROR) {
        rejected++;
        results++;
        by_code[code]++;
        if (err_seq < -1 || err_seq > PROTO_SEQ_MAX || req.seq != err_seq)
          fail("bad err_seq", input, len, index);
        if (code != PROTO_ERR_BAD_CRC && code != PROTO_ERR_BAD_FRAME && code != PROTO_ERR_UNKNOWN_MESSAGE &&
            code != PROTO_ERR_BAD_ARGUMENT && code != PROTO_ERR_FRAME_TOO_LONG)
          fail("unexpected error code", input, len, index);
        if ((code == PROTO_ERR_BAD_ARGUMENT) != (req.msg != PROTO_REQ_NONE))
          fail("msg on error", input, len, index);
      } else if (r == FRAME_REQUEST) {
        accepted++;
        results++;
        if (b != '\n') fail("request accepted before its '\\n'", input, len, index);
        size_t n = line_len - 1;  // without the '\n'
        if (n > 0 && line[n - 1] == '\r') n--;
        uint16_t given;
        if (n < 5 || n + 2 > PROTO_MAX_FRAME_BYTES || line[n - 5] != '*' || !hex4(line + n - 4, &given))
          fail("accepted a line without a valid '*CRC' tail", input, len, index);
        if (crc_bitwise(line, n - 5) != given || req.crc != given)
          fail("accepted a frame with a bad CRC", input, len, index);
        if (req.msg >= PROTO_REQ_COUNT || req.nargs != proto_req_nargs(req.msg) || req.seq < 0 ||
            req.seq > PROTO_SEQ_MAX)
          fail("accepted request out of the tables", input, len, index);
        char canon[PROTO_MAX_FRAME_BYTES * 2];
        int cn = canonical_body(&req, canon, sizeof canon);
        if (cn != (int)(n - 5) || memcmp(canon, line, n - 5) != 0)
          fail("accepted body is not canonical", input, len, index);
        int8_t bad = frame_first_bad_arg(&req);
        for (uint8_t a = 0; a < req.nargs; a++) {
          proto_range_t range = proto_req_arg_range(req.msg, a);
          int out_of_range = req.args[a] < range.min || req.args[a] > range.max;
          if (out_of_range && bad == -1) fail("frame_first_bad_arg missed an argument", input, len, index);
          if (out_of_range) break;
          if (bad == a) fail("frame_first_bad_arg flagged a good argument", input, len, index);
        }
        if (clean && req.seq == expected.seq && req.msg == expected.msg &&
            memcmp(req.args, expected.args, sizeof(int32_t) * expected.nargs) == 0)
          clean_seen = 1;
      }
      if (b == '\n') line_len = 0;
    }
    uint32_t counted = rx.frames_ok + rx.crc_errors + rx.bad_frames + rx.overruns - counted_before;
    if (counted != results) fail("counters do not add up to the results", input, len, index);
    if (clean) {
      clean_total++;
      if (!clean_seen || rx.frames_ok != ok_before + 1)
        fail("a valid request was not accepted", input, len, index);
      clean_ok++;
    }
  }

  // Formatter: random field values; output bounded, CRC right, requests parse back to themselves.
  for (uint64_t i = 0; i < inputs / 10; i++) {
    char out[PROTO_MAX_FRAME_BYTES + 8];
    size_t cap = 1 + below(sizeof out);
    frame_request_t want;
    int is_request;
    size_t n = valid_frame(out, cap, &want, &is_request);
    if (n == 0) continue;
    formatted++;
    if (n > PROTO_MAX_FRAME_BYTES || n >= cap || out[n] != '\0' || out[n - 1] != '\n' || out[n - 6] != '*')
      fail("formatted frame out of bounds", (uint8_t *)out, n, i);
    uint16_t given;
    if (!hex4((uint8_t *)out + n - 5, &given) || crc_bitwise((uint8_t *)out + 1, n - 7) != given)
      fail("formatted frame has a bad CRC", (uint8_t *)out, n, i);
    if (is_request) {
      frame_rx_t back;
      frame_rx_init(&back);
      frame_request_t got;
      uint8_t code;
      int16_t seq;
      frame_result_t r = FRAME_NONE;
      for (size_t k = 0; k < n; k++) r = frame_rx_byte(&back, (uint8_t)out[k], &got, &code, &seq);
      if (r != FRAME_REQUEST || got.seq != want.seq || got.msg != want.msg ||
          memcmp(got.args, want.args, sizeof(int32_t) * want.nargs) != 0)
        fail("formatted request does not parse back", (uint8_t *)out, n, i);
    }
  }

  clock_gettime(CLOCK_MONOTONIC, &t1);
  double secs = (double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec) / 1e9;
  printf(
      "fuzz_frame: %llu inputs (seed %llu) in %.2f s, %llu bytes: %llu frames accepted, %llu lines rejected "
      "(BAD_CRC %llu, BAD_FRAME %llu, UNKNOWN_MESSAGE %llu, BAD_ARGUMENT %llu, FRAME_TOO_LONG %llu), "
      "%llu E-stop bytes, %llu/%llu clean requests accepted, %llu frames formatted; 0 failures\n",
      (unsigned long long)inputs, (unsigned long long)seed, secs, (unsigned long long)bytes,
      (unsigned long long)accepted, (unsigned long long)rejected,
      (unsigned long long)by_code[PROTO_ERR_BAD_CRC], (unsigned long long)by_code[PROTO_ERR_BAD_FRAME],
      (unsigned long long)by_code[PROTO_ERR_UNKNOWN_MESSAGE],
      (unsigned long long)by_code[PROTO_ERR_BAD_ARGUMENT],
      (unsigned long long)by_code[PROTO_ERR_FRAME_TOO_LONG], (unsigned long long)estops,
      (unsigned long long)clean_ok, (unsigned long long)clean_total, (unsigned long long)formatted);
  return 0;
}
