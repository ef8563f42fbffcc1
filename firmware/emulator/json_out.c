/* Minimal JSON writer: appends to a fixed buffer, truncating (never overflowing) when full. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "json_out.h"

static void put(json_t *j, const char *fmt, ...) {
  if (j->len >= j->cap) return;
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(j->buf + j->len, j->cap - j->len, fmt, ap);
  va_end(ap);
  if (n > 0) j->len = j->len + (size_t)n < j->cap ? j->len + (size_t)n : j->cap - 1;
}

static void put_string(json_t *j, const char *s) {
  put(j, "\"");
  for (; *s; s++) {
    unsigned char c = (unsigned char)*s;
    if (c == '"' || c == '\\')
      put(j, "\\%c", c);
    else if (c < 0x20 || c >= 0x7f)
      put(j, "\\u%04x", c);
    else
      put(j, "%c", c);
  }
  put(j, "\"");
}

static void item(json_t *j, const char *key) {
  if (j->has_items[j->depth]) put(j, ",");
  j->has_items[j->depth] = 1;
  if (key) {
    put_string(j, key);
    put(j, ":");
  }
}

static void open_level(json_t *j, const char *key, char opener, char closer) {
  item(j, key);
  put(j, "%c", opener);
  if (j->depth + 1 < JSON_MAX_DEPTH) {
    j->depth++;
    j->has_items[j->depth] = 0;
    j->closer[j->depth] = closer;
  }
}

void j_init(json_t *j, char *buf, size_t cap) {
  j->buf = buf;
  j->cap = cap;
  j->len = 0;
  j->depth = 0;
  j->has_items[0] = 0;
  j->closer[0] = '}';
  buf[0] = 0;
  put(j, "{");
}

void j_obj(json_t *j, const char *key) {
  open_level(j, key, '{', '}');
}
void j_arr(json_t *j, const char *key) {
  open_level(j, key, '[', ']');
}

void j_close(json_t *j) {
  if (j->depth > 0) {
    put(j, "%c", j->closer[j->depth]);
    j->depth--;
  }
}

const char *j_finish(json_t *j) {
  while (j->depth > 0) j_close(j);
  put(j, "}");
  return j->buf;
}

void j_str(json_t *j, const char *key, const char *value) {
  item(j, key);
  if (value)
    put_string(j, value);
  else
    put(j, "null");
}

void j_num(json_t *j, const char *key, double value) {
  item(j, key);
  if (isfinite(value))
    put(j, "%.15g", value);
  else
    put(j, "null");
}

void j_int(json_t *j, const char *key, long long value) {
  item(j, key);
  put(j, "%lld", value);
}

void j_bool(json_t *j, const char *key, int value) {
  item(j, key);
  put(j, value ? "true" : "false");
}

void j_hex(json_t *j, const char *key, const uint8_t *data, size_t n) {
  item(j, key);
  put(j, "\"");
  for (size_t i = 0; i < n; i++) put(j, "%02x", data[i]);
  put(j, "\"");
}
