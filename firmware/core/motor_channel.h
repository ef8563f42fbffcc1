// One motor of the rig: speed estimate, feed-forward + PI control, slew limit, its own faults.
#ifndef MOTOR_CHANNEL_H
#define MOTOR_CHANNEL_H

#include <stdint.h>

#include "config_store.h"
#include "feed_forward.h"
#include "pi_controller.h"
#include "protocol_gen.h"
#include "slew_limiter.h"
#include "speed_estimator.h"

class MotorChannel {
 public:
  enum Mode : uint8_t {
    OFF,       // bridge open at once (faults, E-stop, lease)
    STOPPING,  // duty ramps to 0 through the slew limit (STOP, IDLE)
    SPEED,     // hold a speed (goal in mHz, own frame): PI + feed-forward, or feed-forward alone
    MANUAL,    // hold a duty (goal in ppm, own frame)
  };
  // Fault findings of one tick, as motor A's PROTO_FAULT_* bits (the rig moves them for B).
  enum Fault : uint8_t {
    FAULT_ENCODER = PROTO_FAULT_ENCODER_A,
    FAULT_STALL = PROTO_FAULT_STALL_A,
    FAULT_OVERSPEED = PROTO_FAULT_OVERSPEED_A,
  };

  // Reads this motor's keys (motor 0 = A, 1 = B) and resets all state: only while it is off.
  void configure(uint8_t motor, const ConfigStore &cfg);
  // Bridge open now, not at the next tick.
  void off();

  // One control tick; returns the Fault bits found (closed loop, while driven).
  uint8_t tick(Mode mode, int32_t goal, const EncoderSnapshot &snap, uint32_t now_us);

  int32_t duty_ppm() const { return slew_.output(); }
  // Own frame, signed. Closed loop: measured (sign = the direction last driven, as a
  // single-channel encoder cannot tell); open loop: what the feed-forward map predicts.
  int32_t speed_mhz() const { return speed_mhz_; }
  bool closed_loop() const { return closed_loop_; }
  // The slew limiter has reached the duty the controller asks for.
  bool at_goal() const { return slew_.cut() == 0; }
  // The value that tripped the last fault: duty in permille (ENCODER, STALL) or mHz (OVERSPEED).
  int32_t fault_value() const { return fault_value_; }

 private:
  int32_t goal_duty(Mode mode, int32_t goal);
  uint8_t check_faults(uint32_t speed_before);

  SpeedEstimator estimator_;
  PiController pi_;
  SlewLimiter slew_;
  FeedForward ff_;
  int32_t slew_step_ppm_;
  uint32_t max_mhz_;
  uint16_t stall_ticks_;
  uint16_t quiet_ticks_;     // driven ticks since the last encoder edge
  uint16_t slow_ticks_;      // ticks at high duty with the shaft near standstill
  uint32_t loss_speed_mhz_;  // speed when the current run of quiet ticks began
  int32_t speed_mhz_;
  int32_t target_mhz_;  // last SPEED goal: a sign change restarts the integrator
  int32_t fault_value_;
  uint8_t motor_;
  uint8_t closed_loop_;
  uint8_t over_ticks_;
  bool reverse_;  // the direction last driven
};

#endif
