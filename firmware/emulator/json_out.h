/* Minimal JSON writer for the one-line replies and events of the control channel. */
#ifndef JSON_OUT_H
#define JSON_OUT_H

#include <stddef.h>
#include <stdint.h>

#define JSON_MAX_DEPTH 8

typedef struct {
  char *buf;
  size_t cap, len;
  int depth;
  int has_items[JSON_MAX_DEPTH];
  char closer[JSON_MAX_DEPTH];
} json_t;

void j_init(json_t *j, char *buf, size_t cap); /* starts the top-level object */
const char *j_finish(json_t *j);               /* closes everything, returns buf */
void j_obj(json_t *j, const char *key);        /* key NULL inside arrays */
void j_arr(json_t *j, const char *key);
void j_close(json_t *j);
void j_str(json_t *j, const char *key, const char *value); /* value NULL -> null */
void j_num(json_t *j, const char *key, double value);      /* non-finite -> null */
void j_int(json_t *j, const char *key, long long value);
void j_bool(json_t *j, const char *key, int value);
void j_hex(json_t *j, const char *key, const uint8_t *data, size_t n);

#endif
