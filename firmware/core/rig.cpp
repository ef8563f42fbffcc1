// The rig's supervisor: states, spin target, READY/ARM/FIRE handshake, latched faults, host
// lease and E-stop, over the two motor channels and the valve.
//
// Safety lives in the commands: every refusal is decided here, not by the host. FAULT and
// ESTOP open the bridges at once and stay until CLEAR; the lease does the same when the host
// that commanded the motion goes quiet while anything is driven. What opens the bridges at once also shuts the valve at
// once. STOP ramps down through the slew limit and lets a running valve pulse end on time: a
// pulse cut short half-strokes the cylinder and leaves the ball somewhere between the still
// turning half-spheres, while the full pulse completes a shot that has already begun.
#include "rig.h"

#include "core.h"
#include "hal.h"
#include "int_math.h"
#include "link.h"
#include "protocol_gen.h"

// One fault bit per motor: the B bit is the A bit shifted by one, so a channel's findings (in
// A bits, MotorChannel::Fault) become motor B's with one shift.
static_assert(PROTO_FAULT_ENCODER_B == PROTO_FAULT_ENCODER_A << 1 &&
                  PROTO_FAULT_STALL_B == PROTO_FAULT_STALL_A << 1 &&
                  PROTO_FAULT_OVERSPEED_B == PROTO_FAULT_OVERSPEED_A << 1,
              "fault bit layout");
static_assert(RIG_MOTOR_A == 0 && RIG_MOTOR_B == 1 && RIG_MOTORS == 2, "motors A and B");
// Per-motor fields on the wire: B's right after A's.
static_assert(PROTO_EVT_SHOT_MEAS_B_MHZ == PROTO_EVT_SHOT_MEAS_A_MHZ + 1 &&
                  PROTO_REC_STATUS_MEAS_B_MHZ == PROTO_REC_STATUS_MEAS_A_MHZ + 1 &&
                  PROTO_REC_STATUS_DUTY_B_PM == PROTO_REC_STATUS_DUTY_A_PM + 1,
              "A, B field order");

static uint8_t motor_fault_bits(uint8_t found, uint8_t motor) {
  return motor == RIG_MOTOR_A ? found : (uint8_t)(found << 1);
}

void Rig::init() {
  // Everything starts at zero: BOOT, no faults, no target, valve shut, every clock at 0; the
  // channels, the valve pin and the lease come from the config.
  static_assert(PROTO_STATE_BOOT == 0, "BOOT is the zero state");
  *this = Rig();
  configure();
}

void Rig::start(uint32_t now_ms) {
  enter(PROTO_STATE_IDLE, PROTO_REASON_BOOT, now_ms);
}

void Rig::configure() {
  for (uint8_t m = 0; m < RIG_MOTORS; m++) {
    motor_[m].configure(m, config);
    manual_ppm_[m] = 0;
  }
  uint8_t pin = (uint8_t)config.get(CFG_VALVE_PIN);
  if (pin != valve_pin_ || state_ == PROTO_STATE_BOOT) hal_valve_config(pin);
  valve_pin_ = pin;
  lease_us_ = (uint32_t)config.get(CFG_LEASE_MS) * 1000;
}

bool Rig::inverted(uint8_t motor) const {
  return config.get(motor == RIG_MOTOR_A ? CFG_INVERT_A : CFG_INVERT_B) != 0;
}

int32_t Rig::spin_frame_mhz(uint8_t motor) const {
  return negate_if(inverted(motor), motor_[motor].speed_mhz());
}

int32_t Rig::worst_error_mhz() const {
  int32_t worst = 0;
  for (uint8_t m = 0; m < RIG_MOTORS; m++) {
    int32_t e = magnitude(spin_frame_mhz(m) - spin_mhz_);
    if (e > worst) worst = e;
  }
  return worst;
}

// READY band: max(tol_pm · |target|, tol_min_mhz) around the target, for both motors.
bool Rig::in_tolerance() const {
  int32_t tol = config.get(CFG_TOL_PM) * magnitude(spin_mhz_) / 1000;
  if (tol < config.get(CFG_TOL_MIN_MHZ)) tol = config.get(CFG_TOL_MIN_MHZ);
  return worst_error_mhz() <= tol;
}

bool Rig::driving() const {
  switch (state_) {
    case PROTO_STATE_SPINUP:
    case PROTO_STATE_READY:
    case PROTO_STATE_ARMED:
    case PROTO_STATE_FIRE:
    case PROTO_STATE_MANUAL:
      return true;
  }
  return motor_[RIG_MOTOR_A].duty_ppm() != 0 || motor_[RIG_MOTOR_B].duty_ppm() != 0;
}

bool Rig::at_rest() const {
  bool resting = state_ == PROTO_STATE_IDLE || state_ == PROTO_STATE_FAULT || state_ == PROTO_STATE_ESTOP ||
                 state_ == PROTO_STATE_BOOT;
  return resting && !driving() && !valve_open_;
}

void Rig::enter(uint8_t state, uint8_t reason, uint32_t now_ms) {
  uint8_t prev = state_;
  state_ = state;
  state_since_ms_ = tol_since_ms_ = now_ms;
  drift_ticks_ = 0;
  if (state == prev) return;
  const int32_t fields[PROTO_EVT_NFIELDS_STATE] = {state, prev, reason};
  link_event(PROTO_EVT_STATE, fields, PROTO_EVT_NFIELDS_STATE);
}

void Rig::all_off() {
  for (uint8_t m = 0; m < RIG_MOTORS; m++) motor_[m].off();
  close_valve();
}

void Rig::close_valve() {
  hal_valve_write(0);
  valve_open_ = 0;
}

void Rig::latch(uint8_t bits, int8_t motor, int32_t value, uint32_t now_ms) {
  all_off();
  faults_ |= bits;
  spin_mhz_ = 0;
  const int32_t fields[PROTO_EVT_NFIELDS_FAULT] = {bits, motor, value};
  link_event(PROTO_EVT_FAULT, fields, PROTO_EVT_NFIELDS_FAULT);
  enter(PROTO_STATE_FAULT, PROTO_REASON_FAULT, now_ms);
}

uint8_t Rig::refuse_when_latched() const {
  if (state_ == PROTO_STATE_ESTOP) return PROTO_ERR_ESTOP_LATCHED;
  if (state_ == PROTO_STATE_FAULT) return PROTO_ERR_FAULT_LATCHED;
  return 0;
}

uint8_t Rig::spin(int32_t spin_mhz, uint32_t now_ms) {
  if (uint8_t refused = refuse_when_latched()) return refused;
  if (state_ == PROTO_STATE_FIRE) return PROTO_ERR_WRONG_STATE;
  if (magnitude(spin_mhz) > config.get(CFG_MAX_MHZ)) return PROTO_ERR_OUT_OF_RANGE;
  spin_mhz_ = spin_mhz;
  enter(PROTO_STATE_SPINUP, PROTO_REASON_COMMAND, now_ms);  // a new target restarts the clocks
  return 0;
}

uint8_t Rig::manual(uint8_t motor, int32_t duty_pm, uint32_t now_ms) {
  if (uint8_t refused = refuse_when_latched()) return refused;
  if (state_ == PROTO_STATE_FIRE) return PROTO_ERR_WRONG_STATE;
  if (state_ != PROTO_STATE_MANUAL) manual_ppm_[RIG_MOTOR_A] = manual_ppm_[RIG_MOTOR_B] = 0;
  manual_ppm_[motor] = duty_pm * 1000;
  spin_mhz_ = 0;
  if (state_ != PROTO_STATE_MANUAL) enter(PROTO_STATE_MANUAL, PROTO_REASON_COMMAND, now_ms);
  return 0;
}

void Rig::stop(uint32_t now_ms) {
  if (refuse_when_latched() || state_ == PROTO_STATE_BOOT) return;  // already off
  spin_mhz_ = 0;  // a valve pulse in progress is left to poll(), which ends it on time
  enter(PROTO_STATE_IDLE, PROTO_REASON_COMMAND, now_ms);
}

void Rig::clear(uint32_t now_ms, int32_t *was, int32_t *faults) {
  *was = PROTO_STATE_IDLE;
  *faults = 0;
  if (!refuse_when_latched()) return;
  *was = state_;
  *faults = faults_;
  faults_ = 0;
  enter(PROTO_STATE_IDLE, PROTO_REASON_CLEARED, now_ms);
}

uint8_t Rig::arm(uint32_t now_ms) {
  if (uint8_t refused = refuse_when_latched()) return refused;
  if (state_ != PROTO_STATE_READY && state_ != PROTO_STATE_ARMED) return PROTO_ERR_NOT_READY;
  enter(PROTO_STATE_ARMED, PROTO_REASON_COMMAND, now_ms);  // ARM again: a fresh window
  return 0;
}

uint8_t Rig::fire(uint32_t now_ms, int32_t *shot, int32_t *valve_ms) {
  if (uint8_t refused = refuse_when_latched()) return refused;
  if (state_ == PROTO_STATE_READY || state_ == PROTO_STATE_FIRE) return PROTO_ERR_NOT_ARMED;
  if (state_ != PROTO_STATE_ARMED) return PROTO_ERR_NOT_READY;
  int32_t fields[PROTO_EVT_NFIELDS_SHOT];  // the speeds at the instant the valve opens
  fields[PROTO_EVT_SHOT_SHOT] = *shot = ++shots_;
  fields[PROTO_EVT_SHOT_SPIN_MHZ] = spin_mhz_;
  for (uint8_t m = 0; m < RIG_MOTORS; m++) fields[PROTO_EVT_SHOT_MEAS_A_MHZ + m] = spin_frame_mhz(m);
  fields[PROTO_EVT_SHOT_VALVE_MS] = *valve_ms = valve_pin_ ? config.get(CFG_VALVE_MS) : 0;
  hal_valve_write(1);
  valve_open_ = valve_pin_ != 0;
  fired_ms_ = now_ms;
  enter(PROTO_STATE_FIRE, PROTO_REASON_COMMAND, now_ms);
  link_event(PROTO_EVT_SHOT, fields, PROTO_EVT_NFIELDS_SHOT);
  return 0;
}

void Rig::estop(uint32_t now_ms) {
  all_off();
  spin_mhz_ = 0;
  if (state_ != PROTO_STATE_ESTOP) enter(PROTO_STATE_ESTOP, PROTO_REASON_ESTOP, now_ms);
}

void Rig::frame_received(uint32_t now_us) {
  frame_us_ = now_us;
  link_lapsed_ = 0;
}

void Rig::take_lease(uint16_t token) {
  lease_token_ = token;
  renew_lease(token);
}

// Not inlined: take_lease() and the PING handler share it (each copy costs ~90 bytes of AVR flash).
__attribute__((noinline)) bool Rig::renew_lease(uint16_t token) {
  if (token != lease_token_) return false;  // a second host's keepalive keeps nothing running
  lease_renewed_us_ = frame_us_;
  lease_lapsed_ = 0;
  lease_renewals_++;
  return true;
}

void Rig::tick(uint32_t now_ms, uint32_t now_us, const EncoderSnapshot snaps[RIG_MOTORS]) {
  MotorChannel::Mode mode = MotorChannel::SPEED;
  switch (state_) {
    case PROTO_STATE_BOOT:
    case PROTO_STATE_FAULT:
    case PROTO_STATE_ESTOP:
      mode = MotorChannel::OFF;
      break;
    case PROTO_STATE_IDLE:
      mode = MotorChannel::STOPPING;
      break;
    case PROTO_STATE_MANUAL:
      mode = MotorChannel::MANUAL;
      break;
  }
  uint8_t bits = 0;
  int8_t culprit = -1;
  int32_t value = 0;
  for (uint8_t m = 0; m < RIG_MOTORS; m++) {
    int32_t goal = mode == MotorChannel::MANUAL ? manual_ppm_[m] : negate_if(inverted(m), spin_mhz_);
    uint8_t found = motor_[m].tick(mode, goal, snaps[m], now_us);
    if (!found) continue;
    culprit = bits ? -1 : (int8_t)m;
    if (!bits) value = motor_[m].fault_value();
    bits |= motor_fault_bits(found, m);
  }
  if (bits)
    latch(bits, culprit, value, now_ms);
  else
    supervise(now_ms);
}

void Rig::supervise(uint32_t now_ms) {
  bool closed = motor_[RIG_MOTOR_A].closed_loop();
  in_tol_ = in_tolerance();
  if (!in_tol_) tol_since_ms_ = now_ms;
  switch (state_) {
    case PROTO_STATE_SPINUP:
      if (!closed) {
        bool settled = motor_[RIG_MOTOR_A].at_goal() && motor_[RIG_MOTOR_B].at_goal();
        if (settled && now_ms - state_since_ms_ >= (uint32_t)config.get(CFG_SETTLE_MS))
          enter(PROTO_STATE_READY, PROTO_REASON_SETTLED, now_ms);
      } else if (in_tol_ && now_ms - tol_since_ms_ >= (uint32_t)config.get(CFG_HOLD_MS)) {
        enter(PROTO_STATE_READY, PROTO_REASON_IN_TOLERANCE, now_ms);
      } else if (spin_mhz_ && now_ms - state_since_ms_ >= (uint32_t)config.get(CFG_SPINUP_TIMEOUT_MS)) {
        latch(PROTO_FAULT_SPINUP_TIMEOUT, -1, worst_error_mhz(), now_ms);
      }
      break;
    case PROTO_STATE_READY:
    case PROTO_STATE_ARMED:
      drift_ticks_ = (closed && !in_tol_) ? drift_ticks_ + 1 : 0;
      if (drift_ticks_ >= RIG_DRIFT_TICKS) {
        enter(PROTO_STATE_SPINUP, PROTO_REASON_DRIFT, now_ms);
      } else if (state_ == PROTO_STATE_ARMED &&
                 now_ms - state_since_ms_ >= (uint32_t)config.get(CFG_ARM_MS)) {
        enter(PROTO_STATE_READY, PROTO_REASON_ARM_EXPIRED, now_ms);
      }
      break;
  }
}

void Rig::poll(uint32_t now_ms, uint32_t now_us) {
  // The µs clock counts in 4 µs steps (micros()), so "more than lease_us_" on it means at least
  // lease_ms of real silence after the frame: the lease never runs out early. (millis() lags
  // real time by up to 2 ms and could not promise that.) Latched, so the µs clock's wrap after
  // 71 minutes of silence cannot revive it.
  if (now_us - lease_renewed_us_ > lease_us_) lease_lapsed_ = 1;
  if (now_us - frame_us_ > lease_us_) link_lapsed_ = 1;
  if (lease_lapsed_ && driving()) {
    all_off();
    spin_mhz_ = 0;
    lease_expiries_++;
    if (state_ != PROTO_STATE_IDLE) enter(PROTO_STATE_IDLE, PROTO_REASON_LEASE_EXPIRED, now_ms);
  }
  if (valve_open_ && now_ms - fired_ms_ >= (uint32_t)config.get(CFG_VALVE_MS)) close_valve();
  // FIRE ends with the valve pulse, or without a valve when the operator's window has passed.
  if (state_ == PROTO_STATE_FIRE && !valve_open_ &&
      (valve_pin_ || now_ms - state_since_ms_ >= PROTO_MANUAL_FIRE_MS)) {
    bool ready = in_tol_ || !motor_[RIG_MOTOR_A].closed_loop();
    enter(ready ? PROTO_STATE_READY : PROTO_STATE_SPINUP, PROTO_REASON_SHOT_DONE, now_ms);
  }
}

void Rig::status(int32_t *fields) const {
  uint8_t flags = state_ == PROTO_STATE_ARMED ? PROTO_FLAG_ARMED : 0;
  flags |= motor_[RIG_MOTOR_A].closed_loop() ? PROTO_FLAG_ENCODERS : PROTO_FLAG_OPEN_LOOP;
  if (valve_pin_) flags |= PROTO_FLAG_VALVE;
  if (config.status() != PROTO_CFGSTAT_OK) flags |= PROTO_FLAG_CONFIG_DEFAULTS;
  if (!at_rest()) flags |= PROTO_FLAG_MOVING;  // exactly when config changes are refused
  fields[PROTO_REC_STATUS_STATE] = state_;
  fields[PROTO_REC_STATUS_FLAGS] = flags;
  fields[PROTO_REC_STATUS_FAULTS] = faults_;
  fields[PROTO_REC_STATUS_SPIN_MHZ] = spin_mhz_;
  for (uint8_t m = 0; m < RIG_MOTORS; m++) {
    fields[PROTO_REC_STATUS_MEAS_A_MHZ + m] = spin_frame_mhz(m);
    fields[PROTO_REC_STATUS_DUTY_A_PM + m] = motor_[m].duty_ppm() / 1000;
  }
}

uint8_t Rig::caps() const {
  uint8_t caps = motor_[RIG_MOTOR_A].closed_loop() ? PROTO_CAP_ENCODERS : 0;
  return valve_pin_ ? caps | PROTO_CAP_VALVE : caps;
}
