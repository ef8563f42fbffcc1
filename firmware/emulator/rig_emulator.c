/* rig-emulator: runs an Uno firmware ELF in simavr inside the emulated spinrig (see README.md). */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_hex.h>
#include <sim_regbit.h>

#include "rig.h"

static volatile sig_atomic_t stop_signal;
static avr_run_t normal_run;
static FILE *control_out; /* the original stdout; fd 1 itself goes to stderr (see main) */

static void on_signal(int sig) {
  stop_signal = sig;
}

/* ---- helpers shared by the modules ---- */

double rig_seconds(const rig_t *rig, avr_cycle_count_t cycle) {
  (void)rig;
  return (double)cycle / RIG_F_CPU;
}

avr_cycle_count_t rig_cycles(const rig_t *rig, double seconds) {
  (void)rig;
  return (avr_cycle_count_t)llround(seconds * RIG_F_CPU);
}

void rig_emit(rig_t *rig, const char *line) {
  if (fputs(line, control_out) < 0 || fputc('\n', control_out) < 0 || fflush(control_out) != 0) {
    rig->quit = 1; /* nobody listens any more */
    rig->main_pending = 1;
  }
}

void rig_event_begin(rig_t *rig, json_t *j, char *buf, size_t cap, const char *ev, avr_cycle_count_t cycle) {
  j_init(j, buf, cap);
  j_str(j, "ev", ev);
  j_num(j, "t", rig_seconds(rig, cycle));
}

/* xorshift64* (Vigna 2016): reproducible line noise for a given --seed */
uint64_t rig_random(rig_t *rig) {
  uint64_t x = rig->rng;
  x ^= x >> 12;
  x ^= x << 25;
  x ^= x >> 27;
  rig->rng = x;
  return x * 0x2545F4914F6CDD1DULL;
}

static long long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

double rig_rtf_overall(const rig_t *rig) {
  long long wall = now_ns() - rig->wall_start_ns;
  return wall > 0 ? rig_seconds(rig, rig->avr->cycle) * 1e9 / (double)wall : 0.0;
}

/* ---- command line ---- */

static void usage(FILE *f) {
  fprintf(f,
          "usage: rig-emulator --elf PATH [--eeprom FILE] [--ppr N] [--speed X]\n"
          "                    [--no-load-hz A[,B]] [--tau S[,S]] [--deadband F[,F]]\n"
          "                    [--coast-tau S[,S]] [--brake-tau S[,S]] [--ball K] [--seed N] [--trace]\n"
          "                    [--bootloader HEX] [--wiring FAULT[,FAULT...]]\n"
          "Runs the firmware in simavr (ATmega328P, 16 MHz) with two motor plants, encoders,\n"
          "a GPIO probe and UART0 on a pty. First stdout line: {\"pty\": ...}; then line commands\n"
          "on stdin with one JSON reply each (send `help`). See firmware/emulator/README.md.\n");
}

static void bad_argument(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));

static void bad_argument(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  fputs("rig-emulator: ", stderr);
  vfprintf(stderr, fmt, ap);
  fputs("\n", stderr);
  va_end(ap);
  exit(2);
}

static double parse_number(const char *opt, const char *s, double lo, double hi, int lo_open) {
  char *end;
  errno = 0;
  double v = strtod(s, &end);
  if (errno || end == s || *end || !isfinite(v) || v > hi || v < lo || (lo_open && v == lo))
    bad_argument("%s: expected a number %s%g..%g, got '%s'", opt, lo_open ? "above " : "", lo, hi, s);
  return v;
}

/* "A" sets both motors, "A,B" each */
static void parse_pair(const char *opt, const char *s, double lo, double hi, int lo_open, double *a,
                       double *b) {
  char first[64];
  const char *comma = strchr(s, ',');
  if (!comma) {
    *a = *b = parse_number(opt, s, lo, hi, lo_open);
    return;
  }
  size_t n = (size_t)(comma - s);
  if (n >= sizeof first) bad_argument("%s: expected A or A,B, got '%s'", opt, s);
  memcpy(first, s, n);
  first[n] = 0;
  *a = parse_number(opt, first, lo, hi, lo_open);
  *b = parse_number(opt, comma + 1, lo, hi, lo_open);
}

static void parse_options(int argc, char **argv, rig_options_t *o) {
  enum {
    O_ELF = 1000,
    O_EEPROM,
    O_PPR,
    O_SPEED,
    O_NOLOAD,
    O_TAU,
    O_DEADBAND,
    O_COAST,
    O_BRAKE,
    O_BALL,
    O_SEED,
    O_TRACE,
    O_BOOTLOADER,
    O_WIRING,
    O_HELP
  };
  static const struct option longopts[] = {
      {"elf", required_argument, NULL, O_ELF},
      {"eeprom", required_argument, NULL, O_EEPROM},
      {"ppr", required_argument, NULL, O_PPR},
      {"speed", required_argument, NULL, O_SPEED},
      {"no-load-hz", required_argument, NULL, O_NOLOAD},
      {"tau", required_argument, NULL, O_TAU},
      {"deadband", required_argument, NULL, O_DEADBAND},
      {"coast-tau", required_argument, NULL, O_COAST},
      {"brake-tau", required_argument, NULL, O_BRAKE},
      {"ball", required_argument, NULL, O_BALL},
      {"seed", required_argument, NULL, O_SEED},
      {"trace", no_argument, NULL, O_TRACE},
      {"bootloader", required_argument, NULL, O_BOOTLOADER},
      {"wiring", required_argument, NULL, O_WIRING},
      {"help", no_argument, NULL, O_HELP},
      {NULL, 0, NULL, 0},
  };
  memset(o, 0, sizeof *o);
  o->ppr = RIG_PPR;
  o->speed = 1.0;
  o->ball_k = RIG_BALL_K;
  o->seed = 1;
  for (int i = 0; i < 2; i++) {
    o->motor[i].no_load_hz = i ? RIG_NO_LOAD_HZ_B : RIG_NO_LOAD_HZ_A;
    o->motor[i].tau_s = RIG_TAU_S;
    o->motor[i].deadband = RIG_DEADBAND;
    o->motor[i].coast_tau_s = RIG_COAST_TAU_S;
    o->motor[i].brake_tau_s = RIG_BRAKE_TAU_S;
  }
  motor_params_t *a = &o->motor[0], *b = &o->motor[1];
  opterr = 0;
  int c;
  while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
    switch (c) {
      case O_ELF:
        o->elf = optarg;
        break;
      case O_EEPROM:
        o->eeprom = optarg;
        break;
      case O_PPR:
        o->ppr = (int)parse_number("--ppr", optarg, 0, RIG_PPR_MAX, 0);
        if (o->ppr != atof(optarg))
          bad_argument("--ppr: expected an integer 0..%d, got '%s'", RIG_PPR_MAX, optarg);
        break;
      case O_SPEED:
        o->speed = parse_number("--speed", optarg, 0, 1000, 0);
        break;
      case O_NOLOAD:
        parse_pair("--no-load-hz", optarg, 0, 1000, 1, &a->no_load_hz, &b->no_load_hz);
        break;
      case O_TAU:
        parse_pair("--tau", optarg, 0, 100, 1, &a->tau_s, &b->tau_s);
        break;
      case O_DEADBAND:
        parse_pair("--deadband", optarg, 0, 0.95, 0, &a->deadband, &b->deadband);
        break;
      case O_COAST:
        parse_pair("--coast-tau", optarg, 0, 1000, 1, &a->coast_tau_s, &b->coast_tau_s);
        break;
      case O_BRAKE:
        parse_pair("--brake-tau", optarg, 0, 1000, 1, &a->brake_tau_s, &b->brake_tau_s);
        break;
      case O_BALL:
        o->ball_k = parse_number("--ball", optarg, 0, 1000, 0);
        break;
      case O_SEED:
        o->seed = (uint64_t)parse_number("--seed", optarg, 0, 9007199254740992.0, 0);
        break;
      case O_TRACE:
        o->trace = 1;
        break;
      case O_BOOTLOADER:
        o->bootloader = optarg;
        break;
      case O_WIRING: {
        char err[512];
        if (wiring_parse(optarg, &o->wiring, err, sizeof err) != 0) bad_argument("%s", err);
        break;
      }
      case O_HELP:
        usage(stdout);
        exit(0);
      case ':':
        bad_argument("%s needs a value (see --help)", argv[optind - 1]);
      default:
        bad_argument("unknown option '%s' (see --help)", argv[optind - 1]);
    }
  }
  if (optind < argc) bad_argument("unexpected argument '%s' (see --help)", argv[optind]);
  if (!o->elf)
    bad_argument(
        "--elf PATH is required (the firmware image: make firmware builds .pio/build/uno/firmware.elf)");
  if (access(o->elf, R_OK) != 0) bad_argument("--elf %s: %s", o->elf, strerror(errno));
  if (o->bootloader && access(o->bootloader, R_OK) != 0)
    bad_argument("--bootloader %s: %s", o->bootloader, strerror(errno));
}

/* ---- simavr glue ---- */

static void stderr_logger(avr_t *avr, const int level, const char *format, va_list ap) {
  if (level > (avr ? avr->log : LOG_ERROR)) return;
  vfprintf(stderr, format, ap);
}

/* Wall-clock pacing is the main loop's job; simavr's own sleep would pace a second time. */
static void no_sleep(avr_t *avr, avr_cycle_count_t how_long) {
  (void)avr;
  (void)how_long;
}

static void on_avr_reset(avr_io_t *io) {
  rig_t *rig = (rig_t *)((char *)io - offsetof(rig_t, io));
  rig->reset_seen = 1;
  rig->main_pending = 1;
}

static void on_mcusr(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  ((rig_t *)param)->mcusr_shadow = (uint8_t)value;
}

static avr_cycle_count_t io_tick(avr_t *avr, avr_cycle_count_t when, void *param) {
  rig_t *rig = param;
  (void)avr;
  uart_bridge_poll(rig);
  control_poll(rig);
  return when + rig_cycles(rig, 1e-6 * RIG_IO_PERIOD_US);
}

const char *reset_cause_name(reset_cause_t cause) {
  static const char *names[] = {"power-on", "external", "watchdog"};
  return names[cause];
}

static void trace_reset(rig_t *rig) {
  if (!rig->trace) return;
  char buf[160];
  json_t j;
  rig_event_begin(rig, &j, buf, sizeof buf, "reset", rig->avr->cycle);
  j_str(&j, "cause", reset_cause_name(rig->last_reset_cause));
  j_int(&j, "mcusr", rig->last_reset_mcusr);
  rig_emit(rig, j_finish(&j));
}

/* Every reset clears the I/O registers and all cycle timers: restart the harness's timers and
 * re-read the pins. MCUSR keeps the flags it had (they are cleared only by power-on or by the
 * firmware) plus the new cause, as on the chip. */
static void after_reset(rig_t *rig, reset_cause_t cause, int flush_output) {
  avr_t *avr = rig->avr;
  rig->reset_seen = 0;
  avr->data[REG_MCUSR] |= rig->mcusr_shadow;
  if (cause == RESET_EXTERNAL) avr_regbit_set(avr, avr->reset_flags.extrf);
  rig->last_reset_mcusr = rig->mcusr_shadow = avr->data[REG_MCUSR];
  rig->last_reset_cause = cause;
  if (cause == RESET_EXTERNAL)
    rig->resets_external++;
  else
    rig->resets_watchdog++;
  eeprom_save(rig);
  uart_bridge_after_reset(rig, flush_output);
  motors_after_reset(rig);
  gpio_refresh(rig);
  control_after_reset(rig);
  avr_cycle_timer_register(avr, rig_cycles(rig, 1e-6 * RIG_IO_PERIOD_US), io_tick, rig);
  trace_reset(rig);
}

static void handle_main_requests(rig_t *rig) {
  rig->main_pending = 0;
  if (rig->reset_seen) /* not requested by us: the watchdog fired */
    after_reset(rig, RESET_WATCHDOG, 0);
  if (rig->reset_request) {
    rig->in_external_reset = 1;
    avr_reset(rig->avr);
    rig->in_external_reset = 0;
    after_reset(rig, RESET_EXTERNAL, rig->reset_flush);
    rig->reset_request = 0;
    if (!rig->reset_quiet) control_reset_done(rig);
    rig->reset_quiet = 0;
  }
}

/* A crashed or finished core does not advance time by itself; the rig around it does. */
static void run_stopped_core(rig_t *rig) {
  avr_t *avr = rig->avr;
  static int reported;
  if (!reported && rig->trace) {
    char buf[128];
    json_t j;
    rig_event_begin(rig, &j, buf, sizeof buf, "cpu", avr->cycle);
    j_str(&j, "state", avr->state == cpu_Crashed ? "crashed" : "done");
    rig_emit(rig, j_finish(&j));
  }
  reported = 1;
  if (avr->cycle_timers.timer && avr->cycle_timers.timer->when > avr->cycle)
    avr->cycle = avr->cycle_timers.timer->when;
  avr_cycle_timer_process(avr);
  if (avr->run != normal_run) /* the watchdog asked for a reset */
    avr_run(avr);
  if (avr->state != cpu_Crashed && avr->state != cpu_Done) reported = 0;
}

static void pace(rig_t *rig) {
  avr_t *avr = rig->avr;
  long long now = now_ns();
  if (now - rig->rtf_wall_ns >= RIG_RTF_WINDOW_NS) {
    rig->rtf_recent = rig_seconds(rig, avr->cycle - rig->rtf_cycle) * 1e9 / (double)(now - rig->rtf_wall_ns);
    rig->rtf_wall_ns = now;
    rig->rtf_cycle = avr->cycle;
  }
  if (rig->opt.speed <= 0) return;
  long long sim_ns = (long long)(rig_seconds(rig, avr->cycle - rig->cycle_base) * 1e9 / rig->opt.speed);
  long long lead = rig->wall_base_ns + sim_ns - now;
  if (lead > RIG_PACE_SLEEP_NS) {
    int want_stdin = rig->ctl.stdin_open && !rig->ctl.wait_pending && !rig->reset_request;
    uart_bridge_wait_fds(rig, lead, want_stdin);
    uart_bridge_poll(rig);
    control_poll(rig);
  } else if (lead < -RIG_PACE_REBASE_NS) {
    rig->wall_base_ns = now;
    rig->cycle_base = avr->cycle;
    rig->pace_rebases++;
  }
}

/* An Uno's bootloader (e.g. optiboot: build/emulator/optiboot_atmega328.hex, at 0x7C00) in the
 * boot section, with the BOOTRST fuse programmed: every reset starts it, as on a real board. */
static void load_bootloader(rig_t *rig, avr_t *avr) {
  ihex_chunk_p chunks = NULL;
  int n = read_ihex_chunks(rig->opt.bootloader, &chunks);
  if (n <= 0) bad_argument("--bootloader %s: not a readable Intel HEX file", rig->opt.bootloader);
  uint32_t base = chunks[0].baseaddr;
  for (int i = 0; i < n; i++) {
    if (chunks[i].baseaddr < RIG_BOOT_SECTION_MIN || chunks[i].baseaddr + chunks[i].size > avr->flashend + 1)
      bad_argument("--bootloader %s: data at 0x%04X, outside the boot section (0x%04X..0x%04X)",
                   rig->opt.bootloader, chunks[i].baseaddr, RIG_BOOT_SECTION_MIN, avr->flashend);
    if (chunks[i].baseaddr < base) base = chunks[i].baseaddr;
    memcpy(avr->flash + chunks[i].baseaddr, chunks[i].data, chunks[i].size);
  }
  free_ihex_chunks(chunks);
  avr->reset_pc = base;
  avr->pc = base;
  avr->codeend = avr->flashend;
}

static avr_t *make_avr(rig_t *rig) {
  elf_firmware_t *fw = calloc(1, sizeof *fw + 4096); /* slack against header/library skew */
  if (!fw || elf_read_firmware(rig->opt.elf, fw) != 0)
    bad_argument("--elf %s: not a readable AVR ELF image", rig->opt.elf);
  if (fw->mmcu[0] && strcmp(fw->mmcu, RIG_MCU))
    bad_argument("--elf %s: built for %s, the rig is an Uno (%s)", rig->opt.elf, fw->mmcu, RIG_MCU);
  fw->frequency = RIG_F_CPU;
  avr_t *avr = avr_make_mcu_by_name(RIG_MCU);
  if (!avr || avr_init(avr) != 0) {
    fprintf(stderr, "rig-emulator: libsimavr cannot create an %s\n", RIG_MCU);
    exit(1);
  }
  avr->log = LOG_ERROR;
  avr_load_firmware(avr, fw);
  if (rig->opt.bootloader) load_bootloader(rig, avr);
  avr->frequency = RIG_F_CPU;
  avr->sleep = no_sleep;
  normal_run = avr->run;
  free(fw);
  return avr;
}

static void print_banner(rig_t *rig) {
  char buf[1024];
  json_t j;
  j_init(&j, buf, sizeof buf);
  j_str(&j, "pty", rig->uart.path);
  j_int(&j, "pid", (long long)getpid());
  j_str(&j, "elf", rig->opt.elf);
  j_str(&j, "mcu", RIG_MCU);
  j_int(&j, "f_cpu", RIG_F_CPU);
  j_int(&j, "ppr", rig->opt.ppr);
  j_num(&j, "speed", rig->opt.speed);
  j_str(&j, "eeprom", rig->opt.eeprom);
  j_num(&j, "ball_k", rig->opt.ball_k);
  j_int(&j, "seed", (long long)rig->opt.seed);
  j_arr(&j, "no_load_hz");
  j_num(&j, NULL, rig->opt.motor[0].no_load_hz);
  j_num(&j, NULL, rig->opt.motor[1].no_load_hz);
  j_close(&j);
  wiring_status(rig, &j);
  rig_emit(rig, j_finish(&j));
}

int main(int argc, char **argv) {
  static rig_t rig_storage;
  rig_t *rig = &rig_storage;
  parse_options(argc, argv, &rig->opt);

  pid_t parent = getppid();
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) return 0; /* the parent died before we could ask to follow it */
  struct sigaction sa = {.sa_handler = on_signal};
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGHUP, &sa, NULL);
  signal(SIGPIPE, SIG_IGN);

  /* Only the control channel may write to stdout: libsimavr prints some diagnostics with
	 * printf (crash dumps in trace builds), so fd 1 is pointed at stderr for everyone else. */
  int control_fd = dup(1);
  control_out = control_fd >= 0 ? fdopen(control_fd, "w") : NULL;
  if (!control_out || dup2(2, 1) < 0) {
    fprintf(stderr, "rig-emulator: cannot set up the control channel: %s\n", strerror(errno));
    return 1;
  }
  avr_global_logger_set(stderr_logger);
  rig->avr = make_avr(rig);
  avr_t *avr = rig->avr;
  char err[512];
  if (eeprom_load(rig, err, sizeof err) != 0) bad_argument("%s", err);
  rig->rng = rig->opt.seed * 0x9E3779B97F4A7C15ULL + 0x2545F4914F6CDD1DULL;
  rig->trace = rig->opt.trace;
  rig->supply = 1.0;
  rig->last_reset_cause = RESET_POWER_ON;
  rig->last_reset_mcusr = rig->mcusr_shadow = avr->data[REG_MCUSR];
  rig->io.kind = "spinrig";
  rig->io.reset = on_avr_reset;
  avr_register_io(avr, &rig->io);
  avr_irq_register_notify(avr_iomem_getirq(avr, REG_MCUSR, NULL, AVR_IOMEM_IRQ_ALL), on_mcusr, rig);
  if (uart_bridge_init(rig) != 0) return 1;
  motors_init(rig);
  gpio_init(rig);
  control_init(rig);
  avr_cycle_timer_register(avr, rig_cycles(rig, 1e-6 * RIG_IO_PERIOD_US), io_tick, rig);
  print_banner(rig);

  rig->wall_start_ns = rig->wall_base_ns = rig->rtf_wall_ns = now_ns();
  rig->cycle_base = rig->rtf_cycle = avr->cycle;
  while (!rig->quit) {
    if (avr->state == cpu_Crashed || avr->state == cpu_Done) {
      run_stopped_core(rig);
    } else {
      for (int i = 0; i < RIG_PACE_CHECK_RUNS && !rig->main_pending; i++) {
        avr_run(avr);
        if (avr->state == cpu_Crashed || avr->state == cpu_Done) break;
      }
    }
    if (rig->main_pending) handle_main_requests(rig);
    if (stop_signal) rig->quit = 1;
    if (!rig->quit) pace(rig);
  }
  eeprom_save(rig);
  uart_bridge_close(rig);
  return 0;
}
