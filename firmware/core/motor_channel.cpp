// One motor of the rig: speed estimate, feed-forward + PI control, slew limit, its own faults.
//
// Faults, closed loop only, checked while the motor is driven (SPEED or MANUAL):
// - no encoder edge for stall_ms while the duty is RIG_DRIVEN_MARGIN_PPM above the offset that
//   starts the shaft. A single-channel encoder cannot tell a lost encoder from a shaft that does
//   not turn, so the history decides: if the edges broke off while the shaft was turning (speed
//   >= RIG_MOVING_MHZ just before), a shaft cannot stop between two edges by itself: ENCODER. If
//   the drive never got it turning: STALL. (A shaft jammed at speed therefore reports ENCODER.)
// - edges, but the speed below RIG_MOVING_MHZ at duty >= RIG_STALL_DUTY_PPM (which turns a free
//   shaft several times faster) for stall_ms: STALL (a braked or jammed shaft that still creeps).
// - speed above max_mhz for RIG_OVERSPEED_TICKS ticks: OVERSPEED.
#include "motor_channel.h"

#include "fw_defaults.h"
#include "hal.h"
#include "int_math.h"

static_assert(CFG_FF_SLOPE_A_FWD == CFG_FF_OFFSET_A_FWD + 1 &&
                  CFG_FF_OFFSET_A_REV == CFG_FF_OFFSET_A_FWD + 2 &&
                  CFG_FF_SLOPE_A_REV == CFG_FF_OFFSET_A_FWD + 3 &&
                  CFG_FF_OFFSET_B_FWD == CFG_FF_OFFSET_A_FWD + 4 &&
                  CFG_FF_SLOPE_B_REV == CFG_FF_OFFSET_B_FWD + 3,
              "feed-forward keys: A fwd, A rev, B fwd, B rev");

static_assert(RIG_TICK_MS * RIG_TICK_HZ == 1000, "the tick is a whole number of milliseconds");

void MotorChannel::configure(uint8_t motor, const ConfigStore &cfg) {
  motor_ = motor;
  // Each motor's four feed-forward keys: offset and slope forward, then in reverse.
  uint8_t ff = motor == RIG_MOTOR_A ? CFG_FF_OFFSET_A_FWD : CFG_FF_OFFSET_B_FWD;
  ff_.offset_fwd_pm = (uint16_t)cfg.get((CfgIndex)ff);
  ff_.slope_fwd = (uint16_t)cfg.get((CfgIndex)(ff + 1));
  ff_.offset_rev_pm = (uint16_t)cfg.get((CfgIndex)(ff + 2));
  ff_.slope_rev = (uint16_t)cfg.get((CfgIndex)(ff + 3));
  pi_.kp = (uint16_t)cfg.get(CFG_KP);
  pi_.ki = (uint16_t)cfg.get(CFG_KI);
  pi_.b_pm = (uint16_t)cfg.get(CFG_SP_WEIGHT_PM);
  slew_step_ppm_ = cfg.get(CFG_SLEW_PM_S) * RIG_TICK_MS;  // ‰/s · 1000 ppm/‰ · (RIG_TICK_MS / 1000) s
  max_mhz_ = (uint32_t)cfg.get(CFG_MAX_MHZ);
  stall_ticks_ = (uint16_t)((uint16_t)cfg.get(CFG_STALL_MS) / RIG_TICK_MS);
  uint8_t ppr = (uint8_t)cfg.get(CFG_ENC_PPR);
  closed_loop_ = ppr > 0;
  estimator_.reset(ppr);
  reverse_ = false;
  target_mhz_ = 0;
  speed_mhz_ = 0;
  fault_value_ = 0;
  off();
}

void MotorChannel::off() {
  slew_.reset();
  pi_.reset();
  quiet_ticks_ = slow_ticks_ = 0;
  over_ticks_ = 0;
  hal_motor_write(motor_, 0);
}

int32_t MotorChannel::goal_duty(Mode mode, int32_t goal) {
  if (mode == MANUAL) return goal;
  if (mode != SPEED || goal == 0) {
    pi_.reset();
    target_mhz_ = 0;
    return 0;
  }
  if ((goal < 0) != (target_mhz_ < 0) || target_mhz_ == 0) pi_.reset();
  target_mhz_ = goal;
  int32_t ff = ff_.duty_ppm(goal);
  if (!closed_loop_) return ff;
  // The drive never pushes against the target's direction: the encoder has no sign, so the
  // shaft's direction is only known as the one it is driven in.
  int32_t lo = goal > 0 ? 0 : -RIG_DUTY_FULL, hi = goal > 0 ? RIG_DUTY_FULL : 0;
  return pi_(goal, speed_mhz_, ff, lo, hi, slew_.cut());
}

uint8_t MotorChannel::tick(Mode mode, int32_t goal, const EncoderSnapshot &snap, uint32_t now_us) {
  uint32_t speed_before = (uint32_t)magnitude(speed_mhz_);
  if (closed_loop_) speed_mhz_ = negate_if(reverse_, (int32_t)estimator_(snap, now_us));
  if (mode == OFF) {
    off();
  } else {
    int32_t duty = slew_(goal_duty(mode, goal), slew_step_ppm_);
    if (duty) reverse_ = duty < 0;
    hal_motor_write(motor_, duty);
  }
  if (!closed_loop_) speed_mhz_ = ff_.speed_mhz(slew_.output());
  if (!closed_loop_ || (mode != SPEED && mode != MANUAL)) {
    quiet_ticks_ = slow_ticks_ = 0;
    over_ticks_ = 0;
    return 0;
  }
  return check_faults(speed_before);
}

uint8_t MotorChannel::check_faults(uint32_t speed_before) {
  int32_t duty = slew_.output();
  int32_t duty_mag = magnitude(duty);
  uint32_t speed = (uint32_t)magnitude(speed_mhz_);
  if (duty_mag < ff_.offset_ppm(reverse_) + RIG_DRIVEN_MARGIN_PPM || estimator_.fresh())
    quiet_ticks_ = 0;
  else if (quiet_ticks_++ == 0)
    loss_speed_mhz_ = speed_before;
  slow_ticks_ = (duty_mag >= RIG_STALL_DUTY_PPM && speed < (uint32_t)RIG_MOVING_MHZ) ? slow_ticks_ + 1 : 0;
  over_ticks_ = speed > max_mhz_ ? over_ticks_ + 1 : 0;

  uint8_t found = 0;
  if (quiet_ticks_ >= stall_ticks_)
    found = loss_speed_mhz_ >= (uint32_t)RIG_MOVING_MHZ ? FAULT_ENCODER : FAULT_STALL;
  else if (slow_ticks_ >= stall_ticks_)
    found = FAULT_STALL;
  if (found) fault_value_ = duty / 1000;
  if (over_ticks_ >= RIG_OVERSPEED_TICKS) {
    found |= FAULT_OVERSPEED;
    fault_value_ = (int32_t)speed;
  }
  return found;
}
