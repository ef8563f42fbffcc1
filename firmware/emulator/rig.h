/* The emulated rig's state, shared by the harness modules (all on the simulation thread). */
#ifndef RIG_H
#define RIG_H

#include <stddef.h>
#include <stdint.h>

#include <sim_avr.h>
#include <sim_io.h>
#include <avr_uart.h>

#include "json_out.h"
#include "motor_plant.h"
#include "pwm_decode.h"
#include "rig_defaults.h"

/* Wiring mistakes (--wiring, wiring.c); per motor [0] = A, [1] = B. */
typedef struct {
  int enable_jumper[2]; /* ENx jumper left on: the bridge ignores the PWM pin (full drive) */
  int reversed[2];      /* the motor's leads the other way round at the bridge's outputs */
  int dead_encoder[2];  /* an encoder that never counts (its pin floats to the pull-up) */
  int noisy_encoder[2]; /* spurious pulses on the encoder line, also with the shaft at rest */
  int encoders_swapped; /* encoder A on D3 (INT1), encoder B on D2 (INT0) */
  int no_supply;        /* no motor supply on the L298N */
  int valve_unheard;    /* nothing listens on the valve pin */
} rig_wiring_t;

typedef struct {
  const char *elf;
  const char *eeprom; /* NULL: no persistence */
  int ppr;
  double speed; /* sim seconds per wall second; 0 = unpaced */
  motor_params_t motor[2];
  double ball_k;
  uint64_t seed;
  int trace;
  const char *bootloader; /* Intel HEX for the boot section; NULL: none (reset starts at 0) */
  rig_wiring_t wiring;
} rig_options_t;

typedef struct {
  struct rig_t *rig;
  char name;        /* 'a' or 'b' */
  double spin_sign; /* +1 (A) or -1 (B, mounted mirrored) */
  motor_plant_t plant;
  pwm_channel_t pwm;
  /* encoder: the disc's half-pulse interval index k (level = k odd) */
  int enc_bit; /* PORTD bit */
  avr_irq_t *enc_irq;
  int64_t enc_k;
  uint64_t enc_pulses; /* rising edges emitted */
  int enc_unplugged;
  int enc_glitch;     /* a noise glitch is inverting the line right now */
  uint64_t enc_noise; /* spurious rising edges emitted (noisy_encoder) */
  /* last values reported in the trace */
  double traced_duty;
  bridge_state_t traced_state;
} rig_motor_t;

typedef struct {
  int pin;   /* Arduino pin number */
  char port; /* 'B' or 'C' */
  int bit;
  int level, mode;        /* level: driven high; mode: 0 input, 1 input pull-up, 2 output */
  uint64_t rises, pulses; /* pulses = completed high pulses */
  avr_cycle_count_t high_since, last_change;
  double last_high_s;
  struct {
    avr_cycle_count_t cycle;
    uint8_t level;
  } hist[RIG_GPIO_HISTORY];
  int hist_len, hist_next;
} gpio_pin_t;

#define RIG_GPIO_PINS 10

typedef struct {
  avr_cycle_count_t first, last;
  size_t n;
  uint8_t data[RIG_TRACE_BURST];
} uart_burst_t;

typedef struct {
  int master, slave; /* -1 when unplugged */
  char path[128];
  avr_uart_t *uart;
  avr_irq_t *in_irq;
  int baud_set; /* the firmware has written UBRR0L since the last reset */
  /* host -> AVR */
  uint8_t rxq[RIG_RX_QUEUE];
  size_t rx_head, rx_len;
  uint64_t noise_pending;
  uint8_t noise_excluded[256];
  avr_cycle_count_t next_slot;
  int feeder_blocked;
  /* AVR -> host */
  struct {
    uint8_t byte;
    avr_cycle_count_t release;
  } inflight[RIG_TX_INFLIGHT];
  size_t inflight_head, inflight_len;
  uint8_t backlog[RIG_TX_BACKLOG];
  size_t backlog_head, backlog_len;
  /* counters */
  uint64_t rx_bytes, rx_noise, rx_dropped, tx_bytes, tx_dropped, pty_opens;
  uint64_t rx_late;    /* bytes the firmware read later than the wire delivered them */
  uint64_t autoresets; /* --bootloader: GET_SYNC taken as avrdude's DTR pulse */
  uart_burst_t rx_burst, tx_burst;
} uart_bridge_t;

typedef struct {
  char line[RIG_LINE_MAX];
  size_t len;
  int overlong;
  int stdin_open;
  int wait_pending;
  avr_cycle_count_t wait_from, wait_until;
} control_t;

typedef enum { RESET_POWER_ON = 0, RESET_EXTERNAL, RESET_WATCHDOG } reset_cause_t;
const char *reset_cause_name(reset_cause_t cause); /* "power-on", "external", "watchdog" */

typedef struct rig_t {
  avr_t *avr;
  avr_io_t io; /* our own module: its .reset callback sees every reset */
  rig_options_t opt;
  rig_motor_t motor[2];
  double supply;
  avr_cycle_count_t plant_cycle;
  gpio_pin_t gpio[RIG_GPIO_PINS];
  uint64_t valve_clicks; /* pulses the valve on RIG_VALVE_PIN answered (none when valve_unheard) */
  uart_bridge_t uart;
  control_t ctl;
  /* resets */
  uint64_t resets_external, resets_watchdog;
  uint8_t mcusr_shadow, last_reset_mcusr;
  reset_cause_t last_reset_cause;
  int in_external_reset, reset_seen, reset_request, reset_flush;
  int reset_quiet; /* the pending reset is the bridge's avrdude auto-reset: no control reply */
  /* main loop requests from callbacks */
  volatile int main_pending;
  int quit;
  int trace;
  /* pacing / real-time factor */
  long long wall_start_ns, wall_base_ns, rtf_wall_ns;
  avr_cycle_count_t cycle_base, rtf_cycle;
  double rtf_recent;
  uint64_t pace_rebases;
  uint64_t rng;
} rig_t;

/* ---- helpers (rig_emulator.c) ---- */
double rig_seconds(const rig_t *rig, avr_cycle_count_t cycle);
avr_cycle_count_t rig_cycles(const rig_t *rig, double seconds);
void rig_emit(rig_t *rig, const char *line); /* one line on the control channel */
void rig_event_begin(rig_t *rig, json_t *j, char *buf, size_t cap, const char *ev, avr_cycle_count_t cycle);
uint64_t rig_random(rig_t *rig);
double rig_rtf_overall(const rig_t *rig); /* simulated / wall seconds since start */

/* ---- motors + encoders (rig_motors.c) ---- */
void motors_init(rig_t *rig);
void motors_after_reset(rig_t *rig);
void motors_sync(rig_t *rig, avr_cycle_count_t cycle);
void motors_set_fault(rig_t *rig, int motor, const char *what, int on);
void motors_hand_turn(rig_t *rig, int motor, double turns, double seconds);
void motors_inputs_changed(rig_t *rig);
void motors_status(rig_t *rig, json_t *j);

/* ---- wiring mistakes (wiring.c) ---- */
int wiring_parse(const char *list, rig_wiring_t *w, char *err, size_t errlen); /* 0 ok, -1 err */
void wiring_status(rig_t *rig, json_t *j);

/* ---- GPIO / valve probe (rig_gpio.c) ---- */
void gpio_init(rig_t *rig);
void gpio_refresh(rig_t *rig);
void gpio_status(rig_t *rig, json_t *j);

/* ---- UART <-> pty (uart_bridge.c) ---- */
int uart_bridge_init(rig_t *rig);  /* 0 ok, -1 error (message on stderr) */
void uart_bridge_poll(rig_t *rig); /* move bytes between the pty and the queues */
void uart_bridge_after_reset(rig_t *rig, int flush_output);
int uart_bridge_unplug(rig_t *rig);
int uart_bridge_replug(rig_t *rig);
void uart_bridge_inject_noise(rig_t *rig, uint64_t count, const uint8_t excluded[256]);
void uart_bridge_clear_noise(rig_t *rig);
void uart_bridge_status(rig_t *rig, json_t *j);
void uart_bridge_close(rig_t *rig);
void uart_bridge_wait_fds(rig_t *rig, long long timeout_ns, int watch_stdin);

/* ---- EEPROM file (eeprom_file.c) ---- */
int eeprom_load(rig_t *rig, char *err, size_t errlen);
int eeprom_save(rig_t *rig);
int eeprom_peek(rig_t *rig, unsigned addr, uint8_t *out, unsigned n);
int eeprom_poke(rig_t *rig, unsigned addr, const uint8_t *data, unsigned n);

/* ---- control channel (control.c) ---- */
void control_init(rig_t *rig);
void control_poll(rig_t *rig); /* read and run whatever commands are complete */
void control_after_reset(rig_t *rig);
void control_reset_done(rig_t *rig);

#endif
