/* The two motor plants wired to the AVR: Timer1 + PORTB/PORTD in, encoder square waves out.
 *
 * Inputs are re-read whenever the firmware touches TCCR1A/B, ICR1, OCR1A/B, PORTB, PORTD (or
 * DDRB/DDRD, which simavr reports through the PORT register's notification), so a duty change
 * is seen at the cycle it happens. The plant is advanced to that cycle with the old inputs
 * first (exact piecewise-constant solution, motor_plant.c).
 *
 * Encoders: a disc with `ppr` slots gives ppr rising edges per revolution at 50 % duty, i.e.
 * 2 * ppr level changes per turn. The shaft angle is integrated exactly, so the k-th level
 * change happens when turns * 2 * ppr crosses k; each edge is scheduled on its own cycle timer
 * at the predicted crossing (re-predicted every plant period and on every input change). The
 * level goes in through the pin IRQ and through AVR_IOCTL_IOPORT_SET_EXTERNAL, so INPUT_PULLUP
 * writes to PORTD/DDRD cannot override it. An unplugged encoder leaves the pin to its pull-up. */
#include <math.h>
#include <string.h>

#include <avr_extint.h>
#include <avr_ioport.h>

#include "rig.h"

static avr_cycle_count_t plant_tick(avr_t *avr, avr_cycle_count_t when, void *param);
static avr_cycle_count_t encoder_timer(avr_t *avr, avr_cycle_count_t when, void *param);
static avr_cycle_count_t noise_timer(avr_t *avr, avr_cycle_count_t when, void *param);

static int motor_index(const rig_motor_t *m) {
  return m == &m->rig->motor[0] ? 0 : 1;
}

/* Nothing drives the encoder's pin: unplugged (inject encoder) or never counting (--wiring). */
static int encoder_silent(const rig_motor_t *m) {
  return m->enc_unplugged || m->rig->opt.wiring.dead_encoder[motor_index(m)];
}

static int encoder_level(const rig_motor_t *m) {
  return (int)((m->enc_k & 1) ^ (m->enc_glitch & 1));
}

static uint16_t reg16(const avr_t *avr, int lo) {
  return avr->data[lo] | avr->data[lo + 1] << 8;
}

/* A pin reads high at the L298N only when driven high (undriven pins are pulled down). */
static int driven_high(const avr_t *avr, int ddr, int port, int bit) {
  return ((avr->data[ddr] & avr->data[port]) >> bit) & 1;
}

static int encoders_fitted(const rig_t *rig) {
  return rig->opt.ppr > 0;
}

static void encoder_drive_pins(rig_t *rig) {
  avr_ioport_external_t ext = {.name = 'D', .mask = 0, .value = 0};
  for (int i = 0; i < 2; i++) {
    rig_motor_t *m = &rig->motor[i];
    if (encoder_silent(m)) continue;
    ext.mask |= 1u << m->enc_bit;
    if (encoder_level(m)) ext.value |= 1u << m->enc_bit;
  }
  avr_ioctl(rig->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL('D'), &ext);
  for (int i = 0; i < 2; i++) {
    rig_motor_t *m = &rig->motor[i];
    if (!encoder_silent(m)) avr_raise_irq(m->enc_irq, (uint32_t)encoder_level(m));
  }
}

static void encoder_step(rig_t *rig, rig_motor_t *m, int64_t k) {
  m->enc_k = k;
  if (encoder_silent(m)) return;
  if (k & 1) m->enc_pulses++;
  encoder_drive_pins(rig);
}

/* Level changes owed up to the plant's present angle, emitted now (both directions: a
 * single-channel disc cannot tell which way it turns). */
static void encoder_catch_up(rig_t *rig, rig_motor_t *m) {
  double pos = m->plant.turns * 2.0 * rig->opt.ppr;
  while (pos >= (double)(m->enc_k + 1)) encoder_step(rig, m, m->enc_k + 1);
  while (pos < (double)m->enc_k) encoder_step(rig, m, m->enc_k - 1);
}

/* Absolute cycle of the motor's next level change, or 0 if none within two plant periods. */
static avr_cycle_count_t encoder_next_edge(rig_t *rig, rig_motor_t *m) {
  if (!encoders_fitted(rig) || m->plant.stalled || m->plant.hz == 0.0) return 0;
  double per_turn = 2.0 * rig->opt.ppr;
  double goal = (m->plant.hz > 0 ? (double)(m->enc_k + 1) : (double)m->enc_k) / per_turn;
  double t = motor_time_to_turns(&m->plant, goal);
  double horizon = 2e-6 * RIG_PLANT_PERIOD_US;
  if (t < 0 || t > horizon) return 0;
  avr_cycle_count_t at = rig->plant_cycle + (avr_cycle_count_t)ceil(t * RIG_F_CPU);
  return at > rig->avr->cycle ? at : rig->avr->cycle + 1;
}

static void encoder_reschedule(rig_t *rig, rig_motor_t *m) {
  avr_cycle_count_t at = encoder_next_edge(rig, m);
  if (at)
    avr_cycle_timer_register(rig->avr, at - rig->avr->cycle, encoder_timer, m);
  else
    avr_cycle_timer_cancel(rig->avr, encoder_timer, m);
}

void motors_sync(rig_t *rig, avr_cycle_count_t cycle) {
  if (cycle <= rig->plant_cycle) return;
  double dt = rig_seconds(rig, cycle - rig->plant_cycle);
  motor_plant_advance(&rig->motor[0].plant, dt);
  motor_plant_advance(&rig->motor[1].plant, dt);
  ball_couple(&rig->motor[0].plant, &rig->motor[1].plant, rig->opt.ball_k, dt);
  rig->plant_cycle = cycle;
  if (encoders_fitted(rig))
    for (int i = 0; i < 2; i++) encoder_catch_up(rig, &rig->motor[i]);
}

static avr_cycle_count_t encoder_timer(avr_t *avr, avr_cycle_count_t when, void *param) {
  rig_motor_t *m = param;
  rig_t *rig = m->rig;
  (void)avr;
  motors_sync(rig, when);
  avr_cycle_count_t next = encoder_next_edge(rig, m);
  return next > when ? next : 0;
}

/* noisy_encoder: glitches at random (exponential intervals, mean 1 / RIG_NOISE_RATE_HZ), each
 * inverting the line for RIG_NOISE_GLITCH_US: one spurious rising edge per glitch, moving or not. */
static avr_cycle_count_t noise_interval(rig_t *rig) {
  double u = ((double)(rig_random(rig) >> 11) + 0.5) / 9007199254740992.0;
  return rig_cycles(rig, -log(u) / RIG_NOISE_RATE_HZ) + 1;
}

static avr_cycle_count_t noise_timer(avr_t *avr, avr_cycle_count_t when, void *param) {
  rig_motor_t *m = param;
  rig_t *rig = m->rig;
  (void)avr;
  motors_sync(rig, when);
  if (encoder_silent(m)) {
    m->enc_glitch = 0;
    return when + noise_interval(rig);
  }
  m->enc_glitch = !m->enc_glitch;
  if (encoder_level(m)) m->enc_noise++; /* the glitch raised the line, or its end did */
  encoder_drive_pins(rig);
  return when + (m->enc_glitch ? rig_cycles(rig, 1e-6 * RIG_NOISE_GLITCH_US) : noise_interval(rig));
}

static avr_cycle_count_t plant_tick(avr_t *avr, avr_cycle_count_t when, void *param) {
  rig_t *rig = param;
  (void)avr;
  motors_sync(rig, when);
  for (int i = 0; i < 2; i++) encoder_reschedule(rig, &rig->motor[i]);
  return when + rig_cycles(rig, 1e-6 * RIG_PLANT_PERIOD_US);
}

static void trace_motor(rig_t *rig, rig_motor_t *m) {
  double duty = motor_signed_duty(&m->plant);
  bridge_state_t state = motor_bridge_state(&m->plant);
  if (duty == m->traced_duty && state == m->traced_state) return;
  m->traced_duty = duty;
  m->traced_state = state;
  if (!rig->trace) return;
  char buf[256];
  json_t j;
  rig_event_begin(rig, &j, buf, sizeof buf, "duty", rig->avr->cycle);
  char name[2] = {m->name, 0};
  j_str(&j, "motor", name);
  j_num(&j, "duty", duty);
  j_str(&j, "dir", bridge_state_name(state));
  j_num(&j, "hz", m->plant.hz);
  rig_emit(rig, j_finish(&j));
}

void motors_inputs_changed(rig_t *rig) {
  avr_t *avr = rig->avr;
  timer1_regs_t regs = {
      .tccr1a = avr->data[REG_TCCR1A],
      .tccr1b = avr->data[REG_TCCR1B],
      .icr1 = reg16(avr, REG_ICR1L),
      .ocr1a = reg16(avr, REG_OCR1AL),
      .ocr1b = reg16(avr, REG_OCR1BL),
  };
  static const int en_bit[2] = {PIN_ENA_BIT, PIN_ENB_BIT};
  static const int in_bits[2][2] = {{PIN_IN1_BIT, PIN_IN2_BIT}, {PIN_IN3_BIT, PIN_IN4_BIT}};
  pwm_channel_t pwm[2];
  int in[2][2];
  int changed = 0;
  for (int i = 0; i < 2; i++) {
    int bit = en_bit[i];
    pwm_decode_timer1(&regs, i, (avr->data[REG_DDRB] >> bit) & 1, (avr->data[REG_PORTB] >> bit) & 1, &pwm[i]);
    for (int k = 0; k < 2; k++) in[i][k] = driven_high(avr, REG_DDRD, REG_PORTD, in_bits[i][k]);
    if (rig->opt.wiring.enable_jumper[i]) pwm[i].duty = 1.0; /* EN tied to 5 V, whatever D9/D10 do */
    motor_plant_t *p = &rig->motor[i].plant;
    if (pwm[i].duty != p->en_duty || in[i][0] != p->in_a || in[i][1] != p->in_b) changed = 1;
    rig->motor[i].pwm = pwm[i];
  }
  if (!changed) return;
  motors_sync(rig, avr->cycle);
  for (int i = 0; i < 2; i++) {
    rig_motor_t *m = &rig->motor[i];
    m->plant.en_duty = pwm[i].duty;
    m->plant.in_a = in[i][0];
    m->plant.in_b = in[i][1];
    encoder_reschedule(rig, m);
    trace_motor(rig, m);
  }
}

static void on_register(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  motors_inputs_changed(param);
}

void motors_init(rig_t *rig) {
  avr_t *avr = rig->avr;
  static const int watched[] = {REG_TCCR1A, REG_TCCR1B, REG_ICR1L, REG_OCR1AL,
                                REG_OCR1BL, REG_PORTB,  REG_PORTD};
  for (size_t i = 0; i < sizeof watched / sizeof watched[0]; i++)
    avr_irq_register_notify(avr_iomem_getirq(avr, watched[i], NULL, AVR_IOMEM_IRQ_ALL), on_register, rig);
  for (int i = 0; i < 2; i++) {
    rig_motor_t *m = &rig->motor[i];
    memset(m, 0, sizeof *m);
    m->rig = rig;
    m->name = (char)('a' + i);
    m->spin_sign = i == 0 ? 1.0 : -1.0;
    m->plant.p = rig->opt.motor[i];
    m->plant.reversed = rig->opt.wiring.reversed[i];
    m->enc_bit = (i == 0) != (rig->opt.wiring.encoders_swapped != 0) ? PIN_ENC_A_BIT : PIN_ENC_B_BIT;
    m->enc_irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), m->enc_bit);
    m->traced_state = BRIDGE_COAST;
    m->plant.supply = rig->opt.wiring.no_supply ? 0.0 : rig->supply;
  }
  rig->plant_cycle = avr->cycle;
  motors_after_reset(rig);
}

/* A reset clears every I/O register (PIND included) and every cycle timer; the shafts keep
 * turning and coast, since the enable pins are now undriven inputs.
 * INT0/INT1 come out of reset in "low level" mode (EICRA = 0), where simavr re-checks a low pin
 * on every single cycle (an ioctl each time: the simulation ran 5x slower with an encoder
 * resting on a dark slot). Turned off, a low level raises the flag once, like a falling edge;
 * firmware that really uses level-triggered INT0/INT1 would notice, the rig's does not. */
void motors_after_reset(rig_t *rig) {
  avr_t *avr = rig->avr;
  avr_extint_set_strict_lvl_trig(avr, 0, 0);
  avr_extint_set_strict_lvl_trig(avr, 1, 0);
  if (encoders_fitted(rig)) {
    for (int i = 0; i < 2; i++) {
      rig_motor_t *m = &rig->motor[i];
      m->enc_glitch = 0;
      if (!encoder_silent(m) && (m->enc_k & 1)) avr->data[REG_PIND] |= (uint8_t)(1u << m->enc_bit);
      if (rig->opt.wiring.noisy_encoder[i])
        avr_cycle_timer_register(avr, noise_interval(rig), noise_timer, m);
    }
    encoder_drive_pins(rig);
  }
  motors_inputs_changed(rig);
  avr_cycle_timer_register(avr, rig_cycles(rig, 1e-6 * RIG_PLANT_PERIOD_US), plant_tick, rig);
  for (int i = 0; i < 2; i++) encoder_reschedule(rig, &rig->motor[i]);
}

void motors_set_fault(rig_t *rig, int motor, const char *what, int on) {
  motors_sync(rig, rig->avr->cycle);
  rig_motor_t *m = &rig->motor[motor];
  if (!strcmp(what, "stall")) {
    m->plant.stalled = on;
    if (on) m->plant.hz = 0.0;
  } else if (!strcmp(what, "encoder")) {
    m->enc_unplugged = on;
    if (encoders_fitted(rig)) {
      encoder_drive_pins(rig);
      if (on) {
        /* nothing drives the pin now: it floats to its pull-up, if enabled */
        int pull = ((rig->avr->data[REG_PORTD] & ~rig->avr->data[REG_DDRD]) >> m->enc_bit) & 1;
        if (pull) avr_raise_irq(m->enc_irq, 1);
      }
    }
  } else if (!strcmp(what, "supply")) {
    m->plant.supply = rig->opt.wiring.no_supply ? 0.0 : rig->supply;
  }
  encoder_reschedule(rig, m);
}

void motors_hand_turn(rig_t *rig, int motor, double turns, double seconds) {
  motors_sync(rig, rig->avr->cycle);
  motor_hand_turn(&rig->motor[motor].plant, turns, seconds);
  encoder_reschedule(rig, &rig->motor[motor]);
}

void motors_status(rig_t *rig, json_t *j) {
  motors_sync(rig, rig->avr->cycle);
  j_obj(j, "motors");
  for (int i = 0; i < 2; i++) {
    rig_motor_t *m = &rig->motor[i];
    char name[2] = {m->name, 0};
    double hz_ss, tau;
    motor_target(&m->plant, &hz_ss, &tau);
    j_obj(j, name);
    j_num(j, "duty", motor_signed_duty(&m->plant));
    j_num(j, "en_duty", m->plant.en_duty);
    j_str(j, "dir", bridge_state_name(motor_bridge_state(&m->plant)));
    j_arr(j, "in");
    j_int(j, NULL, m->plant.in_a);
    j_int(j, NULL, m->plant.in_b);
    j_close(j);
    j_num(j, "hz", m->plant.hz);
    j_num(j, "spin_hz", m->plant.hz * m->spin_sign);
    j_num(j, "target_hz", m->plant.stalled ? 0.0 : hz_ss);
    j_num(j, "turns", m->plant.turns);
    j_int(j, "pulses", (long long)m->enc_pulses);
    j_int(j, "noise_pulses", (long long)m->enc_noise);
    j_str(j, "encoder",
          !encoders_fitted(rig)                          ? "none"
          : m->enc_unplugged                             ? "unplugged"
          : rig->opt.wiring.dead_encoder[motor_index(m)] ? "dead"
                                                         : "ok");
    j_bool(j, "stalled", m->plant.stalled);
    j_num(j, "hand_left_s", m->plant.hand_left_s);
    j_arr(j, "faults");
    if (m->enc_unplugged) j_str(j, NULL, "encoder");
    if (m->plant.stalled) j_str(j, NULL, "stall");
    j_close(j);
    j_obj(j, "pwm");
    j_int(j, "wgm", m->pwm.wgm);
    j_int(j, "com", m->pwm.com);
    j_int(j, "top", m->pwm.top);
    j_int(j, "ocr", m->pwm.ocr);
    j_str(j, "source", pwm_source_name(m->pwm.source));
    j_close(j);
    j_obj(j, "params");
    j_num(j, "no_load_hz", m->plant.p.no_load_hz);
    j_num(j, "tau_s", m->plant.p.tau_s);
    j_num(j, "deadband", m->plant.p.deadband);
    j_num(j, "coast_tau_s", m->plant.p.coast_tau_s);
    j_num(j, "brake_tau_s", m->plant.p.brake_tau_s);
    j_close(j);
    j_close(j);
  }
  j_close(j);
}
