/* Control channel: line commands on stdin, one single-line JSON reply each on stdout.
 * Commands are answered strictly in order; `wait`, `until` and `reset` reply when done, and
 * the commands after them are read only then. Trace events are lines with an "ev" key. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "rig.h"

#define MAX_ARGS 8
#define REPLY_MAX 32768

typedef enum { CMD_OK, CMD_DEFER, CMD_ERR } cmd_result_t;
typedef cmd_result_t (*cmd_fn)(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen);

typedef struct {
  const char *name, *usage;
  cmd_fn fn;
} command_t;

static const command_t *commands(void);
static avr_cycle_count_t wait_timer(avr_t *avr, avr_cycle_count_t when, void *param);

static struct {
  char buf[8192];
  size_t len;
  int eof;
} input;

static cmd_result_t fail(char *err, size_t errlen, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static cmd_result_t fail(char *err, size_t errlen, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(err, errlen, fmt, ap);
  va_end(ap);
  return CMD_ERR;
}

static const char *cpu_state_name(int state) {
  switch (state) {
    case cpu_Running:
      return "running";
    case cpu_Sleeping:
      return "sleeping";
    case cpu_Done:
      return "done";
    case cpu_Crashed:
      return "crashed";
    case cpu_Stopped:
      return "stopped";
    default:
      return "other";
  }
}

/* motor selector: a, b or both (default both); bit 0 = A, bit 1 = B */
static int parse_motors(int argc, char **argv, int index) {
  if (argc <= index || !strcmp(argv[index], "both")) return 3;
  if (!strcmp(argv[index], "a")) return 1;
  if (!strcmp(argv[index], "b")) return 2;
  return 0;
}

static int parse_double(const char *s, double *out) {
  char *end;
  errno = 0;
  double v = strtod(s, &end);
  if (errno || end == s || *end || !isfinite(v)) return -1;
  *out = v;
  return 0;
}

static int parse_uint(const char *s, unsigned long long max, unsigned long long *out) {
  char *end;
  if (!s || !*s || *s == '-') return -1;
  errno = 0;
  unsigned long long v = strtoull(s, &end, 0);
  if (errno || *end || v > max) return -1;
  *out = v;
  return 0;
}

static void faults_status(rig_t *rig, json_t *j) {
  j_obj(j, "faults");
  j_arr(j, "encoder");
  for (int i = 0; i < 2; i++)
    if (rig->motor[i].enc_unplugged) j_str(j, NULL, i ? "b" : "a");
  j_close(j);
  j_arr(j, "stall");
  for (int i = 0; i < 2; i++)
    if (rig->motor[i].plant.stalled) j_str(j, NULL, i ? "b" : "a");
  j_close(j);
  j_num(j, "supply", rig->supply);
  j_int(j, "noise_pending", (long long)rig->uart.noise_pending);
  j_bool(j, "unplugged", rig->uart.master < 0);
  j_close(j);
}

static void resets_status(rig_t *rig, json_t *j) {
  j_obj(j, "resets");
  j_int(j, "power_on", 1);
  j_int(j, "external", (long long)rig->resets_external);
  j_int(j, "watchdog", (long long)rig->resets_watchdog);
  j_int(j, "total", 1 + (long long)(rig->resets_external + rig->resets_watchdog));
  j_str(j, "last_cause", reset_cause_name(rig->last_reset_cause));
  j_int(j, "last_mcusr", rig->last_reset_mcusr);
  j_close(j);
}

static cmd_result_t cmd_status(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  (void)argc;
  (void)argv;
  (void)err;
  (void)errlen;
  avr_t *avr = rig->avr;
  j_num(j, "t", rig_seconds(rig, avr->cycle));
  j_int(j, "cycles", (long long)avr->cycle);
  j_num(j, "rtf", rig->rtf_recent > 0 ? rig->rtf_recent : rig_rtf_overall(rig));
  j_num(j, "rtf_avg", rig_rtf_overall(rig));
  j_num(j, "speed", rig->opt.speed);
  j_str(j, "state", cpu_state_name(avr->state));
  j_num(j, "supply", rig->supply);
  j_num(j, "ball_k", rig->opt.ball_k);
  j_int(j, "ppr", rig->opt.ppr);
  wiring_status(rig, j);
  motors_status(rig, j);
  faults_status(rig, j);
  gpio_status(rig, j);
  uart_bridge_status(rig, j);
  resets_status(rig, j);
  j_str(j, "pty", rig->uart.master >= 0 ? rig->uart.path : NULL);
  j_bool(j, "unplugged", rig->uart.master < 0);
  j_str(j, "eeprom", rig->opt.eeprom);
  j_bool(j, "trace", rig->trace);
  j_int(j, "pace_rebases", (long long)rig->pace_rebases);
  return CMD_OK;
}

static cmd_result_t cmd_reset(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  (void)j;
  if (argc > 2 || (argc == 2 && strcmp(argv[1], "flush"))) return fail(err, errlen, "usage: reset [flush]");
  rig->reset_request = 1;
  rig->reset_flush = argc == 2;
  rig->reset_quiet = 0;
  rig->main_pending = 1;
  return CMD_DEFER;
}

void control_reset_done(rig_t *rig) {
  char buf[512];
  json_t j;
  j_init(&j, buf, sizeof buf);
  j_bool(&j, "ok", 1);
  j_str(&j, "cmd", "reset");
  j_num(&j, "t", rig_seconds(rig, rig->avr->cycle));
  j_int(&j, "mcusr", rig->last_reset_mcusr);
  resets_status(rig, &j);
  rig_emit(rig, j_finish(&j));
}

static cmd_result_t set_faults(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen,
                               int on) {
  const char *what = argc > 1 ? argv[1] : "";
  j_str(j, "what", what);
  if (!strcmp(what, "encoder") || !strcmp(what, "stall")) {
    int mask = parse_motors(argc, argv, 2);
    if (!mask || argc > 3) return fail(err, errlen, "usage: %s <encoder|stall> [a|b|both]", argv[0]);
    for (int i = 0; i < 2; i++)
      if (mask & (1 << i)) motors_set_fault(rig, i, what, on);
    j_str(j, "motors", mask == 3 ? "both" : mask == 1 ? "a" : "b");
    return CMD_OK;
  }
  if (!strcmp(what, "sag")) {
    double factor = 1.0;
    if (on && (argc != 3 || parse_double(argv[2], &factor) || factor < 0 || factor > 1))
      return fail(err, errlen, "usage: inject sag <factor 0..1>");
    rig->supply = factor;
    for (int i = 0; i < 2; i++) motors_set_fault(rig, i, "supply", 1);
    j_num(j, "supply", rig->supply);
    return CMD_OK;
  }
  if (!strcmp(what, "noise")) {
    if (!on) {
      uart_bridge_clear_noise(rig);
      return CMD_OK;
    }
    unsigned long long count;
    if (argc < 3 || parse_uint(argv[2], 1000000, &count) || (argc != 3 && argc != 5) ||
        (argc == 5 && strcmp(argv[3], "exclude")))
      return fail(err, errlen, "usage: inject noise <count> [exclude <byte|lo-hi>[,...]]");
    uint8_t excluded[256] = {0};
    int n_excluded = 0;
    if (argc == 5) {
      char list[RIG_LINE_MAX];
      snprintf(list, sizeof list, "%s", argv[4]);
      for (char *tok = strtok(list, ","); tok; tok = strtok(NULL, ",")) {
        unsigned long long lo, hi;
        char *dash = strchr(tok, '-');
        if (dash) *dash = 0;
        if (parse_uint(tok, 255, &lo) || parse_uint(dash ? dash + 1 : tok, 255, &hi) || hi < lo)
          return fail(err, errlen,
                      "inject noise: '%s' is not a byte value or range "
                      "(0..255, 0x.., lo-hi)",
                      tok);
        for (unsigned long long b = lo; b <= hi; b++) {
          n_excluded += !excluded[b];
          excluded[b] = 1;
        }
      }
      if (n_excluded == 256) return fail(err, errlen, "inject noise: every byte value is excluded");
    }
    uart_bridge_inject_noise(rig, count, excluded);
    j_int(j, "count", (long long)count);
    j_int(j, "excluded", n_excluded);
    return CMD_OK;
  }
  if (!strcmp(what, "unplug")) {
    if (argc != 2) return fail(err, errlen, "usage: %s unplug", argv[0]);
    if (on) {
      if (uart_bridge_unplug(rig) < 0) return fail(err, errlen, "already unplugged");
    } else if (uart_bridge_replug(rig) < 0) {
      return fail(err, errlen, "cannot create a new pty");
    }
    j_str(j, "pty", rig->uart.master >= 0 ? rig->uart.path : NULL);
    if (rig->trace) {
      char buf[256];
      json_t e;
      rig_event_begin(rig, &e, buf, sizeof buf, "pty", rig->avr->cycle);
      j_str(&e, "path", rig->uart.master >= 0 ? rig->uart.path : NULL);
      rig_emit(rig, j_finish(&e));
    }
    return CMD_OK;
  }
  if (!on && !strcmp(what, "all")) {
    for (int i = 0; i < 2; i++) {
      motors_set_fault(rig, i, "encoder", 0);
      motors_set_fault(rig, i, "stall", 0);
    }
    rig->supply = 1.0;
    for (int i = 0; i < 2; i++) motors_set_fault(rig, i, "supply", 1);
    uart_bridge_clear_noise(rig);
    if (uart_bridge_replug(rig) < 0) return fail(err, errlen, "cannot create a new pty");
    j_str(j, "pty", rig->uart.path);
    return CMD_OK;
  }
  return fail(err, errlen, "%s",
              on ? "usage: inject encoder|stall|sag|noise|unplug ..."
                 : "usage: clear encoder|stall|sag|noise|unplug|all ...");
}

static cmd_result_t cmd_inject(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  return set_faults(rig, argc, argv, j, err, errlen, 1);
}

static cmd_result_t cmd_clear(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  return set_faults(rig, argc, argv, j, err, errlen, 0);
}

static cmd_result_t cmd_trace(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  if (argc != 2 || (strcmp(argv[1], "on") && strcmp(argv[1], "off")))
    return fail(err, errlen, "usage: trace on|off");
  rig->trace = !strcmp(argv[1], "on");
  j_bool(j, "trace", rig->trace);
  return CMD_OK;
}

/* hand a|b TURNS SECONDS: the operator turns a half-sphere by hand (motors off, or overpowered) */
static cmd_result_t cmd_hand(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  int mask = argc == 4 ? parse_motors(argc, argv, 1) : 0;
  double turns, seconds;
  if ((mask != 1 && mask != 2) || parse_double(argv[2], &turns) || parse_double(argv[3], &seconds) ||
      fabs(turns) > 1000 || seconds <= 0 || seconds > 600 || fabs(turns) / seconds > 20)
    return fail(err, errlen, "usage: hand a|b <turns, signed> <seconds, > 0; at most 20 turns a second>");
  motors_hand_turn(rig, mask - 1, turns, seconds);
  j_str(j, "motor", mask == 1 ? "a" : "b");
  j_num(j, "turns", turns);
  j_num(j, "seconds", seconds);
  j_num(j, "t", rig_seconds(rig, rig->avr->cycle));
  return CMD_OK;
}

static cmd_result_t start_wait(rig_t *rig, avr_cycle_count_t until) {
  rig->ctl.wait_pending = 1;
  rig->ctl.wait_from = rig->avr->cycle;
  rig->ctl.wait_until = until;
  control_after_reset(rig);
  return CMD_DEFER;
}

static cmd_result_t cmd_wait(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  double s;
  (void)j;
  if (argc != 2 || parse_double(argv[1], &s) || s < 0 || s > 1e6)
    return fail(err, errlen, "usage: wait <sim seconds from now, 0..1e6>");
  return start_wait(rig, rig->avr->cycle + rig_cycles(rig, s));
}

static cmd_result_t cmd_until(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  double t;
  (void)j;
  if (argc != 2 || parse_double(argv[1], &t) || t < 0 || t > 1e7)
    return fail(err, errlen, "usage: until <sim time in seconds>");
  avr_cycle_count_t at = rig_cycles(rig, t);
  return start_wait(rig, at > rig->avr->cycle ? at : rig->avr->cycle);
}

static int hex_digit(char c) {
  return isdigit((unsigned char)c) ? c - '0' : isxdigit((unsigned char)c) ? (tolower(c) - 'a' + 10) : -1;
}

static cmd_result_t cmd_eeprom(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  unsigned long long addr, n;
  static const char usage[] =
      "usage: eeprom read <addr> <count> | eeprom write <addr> <hex bytes> | eeprom save";
  if (argc == 2 && !strcmp(argv[1], "save")) {
    if (!rig->opt.eeprom) return fail(err, errlen, "no --eeprom file to save to");
    if (eeprom_save(rig) < 0) return fail(err, errlen, "cannot write %s", rig->opt.eeprom);
    j_str(j, "file", rig->opt.eeprom);
    return CMD_OK;
  }
  if (argc != 4 || parse_uint(argv[2], RIG_EEPROM_SIZE - 1, &addr)) return fail(err, errlen, "%s", usage);
  if (!strcmp(argv[1], "read")) {
    uint8_t data[RIG_EEPROM_SIZE];
    if (parse_uint(argv[3], RIG_EEPROM_SIZE, &n) || eeprom_peek(rig, (unsigned)addr, data, (unsigned)n))
      return fail(err, errlen, "eeprom read: addr + count must fit in %u bytes", RIG_EEPROM_SIZE);
    j_int(j, "addr", (long long)addr);
    j_hex(j, "hex", data, (size_t)n);
    return CMD_OK;
  }
  if (!strcmp(argv[1], "write")) {
    uint8_t data[RIG_EEPROM_SIZE];
    size_t len = strlen(argv[3]);
    if (len % 2 || len / 2 > RIG_EEPROM_SIZE)
      return fail(err, errlen, "eeprom write: '%s' is not an even number of hex digits", argv[3]);
    for (size_t i = 0; i < len / 2; i++) {
      int hi = hex_digit(argv[3][2 * i]), lo = hex_digit(argv[3][2 * i + 1]);
      if (hi < 0 || lo < 0) return fail(err, errlen, "eeprom write: '%s' is not hex", argv[3]);
      data[i] = (uint8_t)(hi << 4 | lo);
    }
    if (eeprom_poke(rig, (unsigned)addr, data, (unsigned)(len / 2)))
      return fail(err, errlen, "eeprom write: addr + count must fit in %u bytes", RIG_EEPROM_SIZE);
    j_int(j, "addr", (long long)addr);
    j_int(j, "n", (long long)(len / 2));
    return CMD_OK;
  }
  return fail(err, errlen, "%s", usage);
}

static cmd_result_t cmd_quit(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  (void)argc;
  (void)argv;
  (void)err;
  (void)errlen;
  j_bool(j, "eeprom_saved", rig->opt.eeprom && eeprom_save(rig) == 0);
  rig->quit = 1;
  rig->main_pending = 1;
  return CMD_OK;
}

static cmd_result_t cmd_ping(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  (void)argc;
  (void)argv;
  (void)err;
  (void)errlen;
  j_num(j, "t", rig_seconds(rig, rig->avr->cycle));
  return CMD_OK;
}

static cmd_result_t cmd_help(rig_t *rig, int argc, char **argv, json_t *j, char *err, size_t errlen) {
  (void)rig;
  (void)argc;
  (void)argv;
  (void)err;
  (void)errlen;
  j_arr(j, "commands");
  for (const command_t *c = commands(); c->name; c++) j_str(j, NULL, c->usage);
  j_close(j);
  return CMD_OK;
}

static const command_t *commands(void) {
  static const command_t table[] = {
      {"status", "status", cmd_status},
      {"ping", "ping", cmd_ping},
      {"reset", "reset [flush]", cmd_reset},
      {"inject",
       "inject encoder|stall [a|b|both] | sag <factor> | noise <count> [exclude <b|lo-hi>[,...]] | unplug",
       cmd_inject},
      {"clear", "clear encoder|stall [a|b|both] | sag | noise | unplug | all", cmd_clear},
      {"trace", "trace on|off", cmd_trace},
      {"hand", "hand a|b <turns> <seconds>", cmd_hand},
      {"wait", "wait <sim seconds>", cmd_wait},
      {"until", "until <sim time s>", cmd_until},
      {"eeprom", "eeprom read <addr> <n> | write <addr> <hex> | save", cmd_eeprom},
      {"help", "help", cmd_help},
      {"quit", "quit", cmd_quit},
      {NULL, NULL, NULL},
  };
  return table;
}

static void reply_error(rig_t *rig, const char *cmd, const char *message) {
  char buf[1024];
  json_t j;
  j_init(&j, buf, sizeof buf);
  j_bool(&j, "ok", 0);
  j_str(&j, "cmd", cmd);
  j_str(&j, "error", message);
  rig_emit(rig, j_finish(&j));
}

/* returns 1 if the command was deferred */
static int run_line(rig_t *rig, char *line) {
  char *argv[MAX_ARGS + 1];
  int argc = 0;
  for (char *tok = strtok(line, " \t\r"); tok; tok = strtok(NULL, " \t\r")) {
    if (argc == MAX_ARGS) {
      reply_error(rig, argv[0], "too many arguments");
      return 0;
    }
    argv[argc++] = tok;
  }
  if (argc == 0) return 0;
  const command_t *c = commands();
  while (c->name && strcmp(c->name, argv[0])) c++;
  if (!c->name) {
    char msg[256];
    snprintf(msg, sizeof msg, "unknown command '%.64s': try help", argv[0]);
    reply_error(rig, argv[0], msg);
    return 0;
  }
  static char buf[REPLY_MAX];
  char err[256] = "";
  json_t j;
  j_init(&j, buf, sizeof buf);
  j_bool(&j, "ok", 1);
  j_str(&j, "cmd", c->name);
  cmd_result_t r = c->fn(rig, argc, argv, &j, err, sizeof err);
  if (r == CMD_OK)
    rig_emit(rig, j_finish(&j));
  else if (r == CMD_ERR)
    reply_error(rig, c->name, err);
  return r == CMD_DEFER;
}

static void read_stdin(rig_t *rig) {
  control_t *ctl = &rig->ctl;
  if (!ctl->stdin_open || input.eof || input.len == sizeof input.buf) return;
  struct pollfd p = {.fd = 0, .events = POLLIN};
  if (poll(&p, 1, 0) <= 0) return;
  ssize_t n = read(0, input.buf + input.len, sizeof input.buf - input.len);
  if (n > 0)
    input.len += (size_t)n;
  else if (n == 0 || (errno != EINTR && errno != EAGAIN))
    input.eof = 1;
}

void control_poll(rig_t *rig) {
  control_t *ctl = &rig->ctl;
  read_stdin(rig);
  size_t start = 0;
  while (!ctl->wait_pending && !rig->reset_request && !rig->quit && start < input.len) {
    char *nl = memchr(input.buf + start, '\n', input.len - start);
    if (!nl) break;
    size_t n = (size_t)(nl - (input.buf + start));
    if (ctl->overlong) {
      ctl->overlong = 0;
      reply_error(rig, "", "line too long");
    } else {
      char line[RIG_LINE_MAX];
      size_t copy = n < sizeof line - 1 ? n : sizeof line - 1;
      memcpy(line, input.buf + start, copy);
      line[copy] = 0;
      if (n >= sizeof line - 1)
        reply_error(rig, "", "line too long");
      else
        run_line(rig, line);
    }
    start += n + 1;
  }
  memmove(input.buf, input.buf + start, input.len - start);
  input.len -= start;
  if (input.len == sizeof input.buf) { /* no newline in a full buffer: drop it */
    ctl->overlong = 1;
    input.len = 0;
  }
  /* stdin closed (the parent is gone, or a script ended): quit once the commands it sent
	 * are done, so a dead parent never leaves the harness running */
  if (input.eof && ctl->stdin_open && !ctl->wait_pending && !rig->reset_request &&
      !memchr(input.buf, '\n', input.len)) {
    ctl->stdin_open = 0;
    rig->quit = 1;
    rig->main_pending = 1;
  }
}

static avr_cycle_count_t wait_timer(avr_t *avr, avr_cycle_count_t when, void *param) {
  rig_t *rig = param;
  (void)avr;
  if (!rig->ctl.wait_pending) return 0;
  rig->ctl.wait_pending = 0;
  char buf[160];
  json_t j;
  j_init(&j, buf, sizeof buf);
  j_bool(&j, "ok", 1);
  j_str(&j, "cmd", "wait");
  j_num(&j, "t", rig_seconds(rig, when));
  j_num(&j, "from", rig_seconds(rig, rig->ctl.wait_from));
  rig_emit(rig, j_finish(&j));
  return 0;
}

void control_after_reset(rig_t *rig) {
  if (!rig->ctl.wait_pending) return;
  avr_cycle_count_t now = rig->avr->cycle;
  avr_cycle_count_t at = rig->ctl.wait_until;
  avr_cycle_timer_register(rig->avr, at > now ? at - now : 1, wait_timer, rig);
}

void control_init(rig_t *rig) {
  memset(&rig->ctl, 0, sizeof rig->ctl);
  rig->ctl.stdin_open = 1;
}
