// The rig's supervisor: states, spin target, READY/ARM/FIRE handshake, latched faults, host
// lease and E-stop, over the two motor channels and the valve.
#ifndef RIG_H
#define RIG_H

#include <stdint.h>

#include "config_store.h"
#include "fw_defaults.h"
#include "motor_channel.h"

class Rig {
 public:
  // Motors off, state BOOT. The rig reads its keys from the global config (core.h).
  void init();
  // BOOT -> IDLE (after the BOOT event went out).
  void start(uint32_t now_ms);
  // Re-reads the config into the channels, the valve pin and the lease; only while at_rest().
  void configure();

  // Commands: 0 when done, else the PROTO_ERR_* code to NAK with.
  uint8_t spin(int32_t spin_mhz, uint32_t now_ms);
  uint8_t manual(uint8_t motor, int32_t duty_pm, uint32_t now_ms);
  void stop(uint32_t now_ms);
  void clear(uint32_t now_ms, int32_t *was, int32_t *faults);
  uint8_t arm(uint32_t now_ms);
  uint8_t fire(uint32_t now_ms, int32_t *shot, int32_t *valve_ms);
  void estop(uint32_t now_ms);  // the E-stop byte: acts before returning
  // Any accepted frame, stamped once its last byte was read: the link's silence clock, and the
  // time the lease calls below count from.
  void frame_received(uint32_t now_us);
  // The host lease belongs to the token of the last accepted SPIN or MOTOR (the host that
  // commanded motion); only a PING with that token renews it (true), any other frame does not.
  void take_lease(uint16_t token);
  bool renew_lease(uint16_t token);

  void tick(uint32_t now_ms, uint32_t now_us, const EncoderSnapshot snaps[RIG_MOTORS]);
  void poll(uint32_t now_ms, uint32_t now_us);  // every main-loop pass: lease, valve pulse end

  uint8_t state() const { return state_; }
  // Nothing moves: motors off and the valve shut (config may change).
  bool at_rest() const;
  // No accepted frame at all for more than lease_ms; until the next one (the reply cache goes).
  bool link_lapsed() const { return link_lapsed_; }
  void status(int32_t *fields) const;  // PROTO_REC_STATUS_NFIELDS values
  uint8_t caps() const;                // PROTO_CAP_* bits
  uint32_t lease_expiries() const { return lease_expiries_; }
  uint32_t lease_renewals() const { return lease_renewals_; }

 private:
  bool driving() const;
  bool in_tolerance() const;
  bool inverted(uint8_t motor) const;  // own frame = −spin frame (invert_a / invert_b)
  int32_t spin_frame_mhz(uint8_t motor) const;
  int32_t worst_error_mhz() const;
  void enter(uint8_t state, uint8_t reason, uint32_t now_ms);
  void all_off();
  void close_valve();
  void latch(uint8_t bits, int8_t motor, int32_t value, uint32_t now_ms);
  void supervise(uint32_t now_ms);
  uint8_t refuse_when_latched() const;

  MotorChannel motor_[RIG_MOTORS];
  int32_t spin_mhz_;
  uint32_t state_since_ms_;
  uint32_t tol_since_ms_;
  uint32_t fired_ms_;          // when the valve last opened
  uint32_t frame_us_;          // last accepted frame
  uint32_t lease_renewed_us_;  // last renewal by the lease's token
  uint32_t lease_us_;
  uint32_t lease_expiries_;
  uint32_t lease_renewals_;
  uint16_t lease_token_;  // 0: nobody commanded motion since boot
  uint16_t shots_;
  uint8_t state_;
  uint8_t faults_;
  uint8_t drift_ticks_;
  uint8_t valve_pin_;
  uint8_t in_tol_;
  uint8_t valve_open_;
  uint8_t lease_lapsed_;
  uint8_t link_lapsed_;
  int32_t manual_ppm_[RIG_MOTORS];
};

#endif
