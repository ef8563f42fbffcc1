// Native tests of the rig's behaviour on simulated motors: spin-up, READY, ARM/FIRE, lease, faults.
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "config_store.h"
#include "fw_defaults.h"
#include "native_hal.h"
#include "sim_rig.h"

static bool is_nak(const Frame &f, const char *request, int code) {
  return f.name == "NAK" && f.request == request && f.fields.size() == 1 && f.fields[0] == code;
}

static bool set(SimRig &rig, int key, int32_t value) {
  return rig.request("CFG_SET", {key, value}).name == "ACK";
}

static bool ready_at(SimRig &rig, int32_t mhz) {
  return rig.request("SPIN", {mhz}).name == "ACK" && rig.run_until_state(PROTO_STATE_READY, 3000);
}

TEST(spin_up_reaches_ready_with_both_motors_in_tolerance) {
  SimRig rig;
  rig.plant[1].no_load_hz = 25.0 * 0.97;  // B weaker: the feed-forward alone is 3 % off
  uint64_t start = rig.now_us;
  CHECK(ready_at(rig, 10000));
  CHECK(rig.now_us - start < 1200000);
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_IN_TOLERANCE);
  rig.run_ms(2000);
  std::vector<int32_t> s = rig.status();
  CHECK_EQ(s[PROTO_REC_STATUS_STATE], PROTO_STATE_READY);
  CHECK(labs(s[PROTO_REC_STATUS_MEAS_A_MHZ] - 10000) <= 50);  // 0.5 %
  CHECK(labs(s[PROTO_REC_STATUS_MEAS_B_MHZ] - 10000) <= 50);
  CHECK(fabs(rig.plant[0].speed_hz - 10.0) < 0.05);
  CHECK(fabs(rig.plant[1].speed_hz + 10.0) < 0.05);  // B is mounted mirrored (invert_b = 1)
  CHECK(s[PROTO_REC_STATUS_FLAGS] & PROTO_FLAG_ENCODERS);
}

TEST(backspin_turns_each_motor_the_other_way) {
  SimRig rig;
  CHECK(ready_at(rig, -16000));
  std::vector<int32_t> s = rig.status();
  CHECK(s[PROTO_REC_STATUS_DUTY_A_PM] < 0 && s[PROTO_REC_STATUS_DUTY_B_PM] > 0);
  CHECK(labs(s[PROTO_REC_STATUS_MEAS_A_MHZ] + 16000) <= 320);
  CHECK(rig.plant[0].speed_hz < -15.5 && rig.plant[1].speed_hz > 15.5);
}

TEST(direction_changes_pass_through_zero_duty) {
  SimRig rig;
  CHECK(ready_at(rig, 10000));
  CHECK(ready_at(rig, -10000));
  for (int m = 0; m < 2; m++) {
    const std::vector<int32_t> &log = board.duty_log[m];
    bool reversed = false;
    for (size_t i = 1; i < log.size(); i++) {
      CHECK(!((log[i - 1] > 0 && log[i] < 0) || (log[i - 1] < 0 && log[i] > 0)));
      reversed = reversed || (log[i - 1] == 0 && log[i] != 0 && i > 2);
    }
    CHECK(reversed);
  }
}

TEST(open_loop_is_ready_after_settle_ms_and_flagged) {
  SimRig rig;
  CHECK(set(rig, PROTO_CFG_ENC_PPR, 0));
  rig.ppr = 0;
  uint64_t start = rig.now_us;
  CHECK(ready_at(rig, 10000));
  CHECK(rig.now_us - start >= PROTO_CFG_SETTLE_MS_DEFAULT * 1000ull);
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_SETTLED);
  std::vector<int32_t> s = rig.status();
  CHECK(s[PROTO_REC_STATUS_FLAGS] & PROTO_FLAG_OPEN_LOOP);
  CHECK(labs(s[PROTO_REC_STATUS_MEAS_A_MHZ] - 10000) <= 20);  // the model's estimate
  CHECK(fabs(rig.plant[0].speed_hz - 10.0) < 0.1);            // the feed-forward matches motor A
  CHECK_EQ(rig.request("HELLO").fields[PROTO_REC_HELLO_CAPS], 0);
}

TEST(open_loop_map_beyond_full_duty_drives_full_duty_and_says_so) {
  SimRig rig;
  CHECK(set(rig, PROTO_CFG_ENC_PPR, 0));
  CHECK(set(rig, PROTO_CFG_FF_SLOPE_A_FWD, 20000));  // a weak motor: 200 ‰/Hz, full duty at 4.7 Hz
  rig.ppr = 0;
  CHECK(ready_at(rig, 16000));
  CHECK_EQ(board.duty_ppm[0], RIG_DUTY_FULL);
  std::vector<int32_t> s = rig.status();
  CHECK_EQ(s[PROTO_REC_STATUS_DUTY_A_PM], 1000);   // within the wire's -1000..1000
  CHECK_EQ(s[PROTO_REC_STATUS_MEAS_A_MHZ], 4700);  // the map's estimate at full duty, not the target
  CHECK(labs(s[PROTO_REC_STATUS_MEAS_B_MHZ] - 16000) <= 20);
}

TEST(drift_leaves_ready_and_disarms) {
  SimRig rig;
  CHECK(ready_at(rig, 10000));
  CHECK(rig.request("ARM").name == "ACK");
  rig.plant[0].supply = 0.5;  // the supply sags: 10 Hz is out of reach
  CHECK(rig.run_until_state(PROTO_STATE_SPINUP, 500));
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_DRIFT);
  CHECK(!(rig.status()[PROTO_REC_STATUS_FLAGS] & PROTO_FLAG_ARMED));
  CHECK(is_nak(rig.request("FIRE"), "FIRE", PROTO_ERR_NOT_READY));
}

TEST(arm_and_fire_are_refused_unless_ready_and_armed) {
  SimRig rig;
  CHECK(is_nak(rig.request("ARM"), "ARM", PROTO_ERR_NOT_READY));
  CHECK(is_nak(rig.request("FIRE"), "FIRE", PROTO_ERR_NOT_READY));
  rig.request("SPIN", {10000});
  CHECK(is_nak(rig.request("ARM"), "ARM", PROTO_ERR_NOT_READY));
  CHECK(rig.run_until_state(PROTO_STATE_READY, 3000));
  CHECK(is_nak(rig.request("FIRE"), "FIRE", PROTO_ERR_NOT_ARMED));
  CHECK(set(rig, PROTO_CFG_ARM_MS, 500) == false);  // the motors run: config is locked
  Frame arm = rig.request("ARM");
  CHECK(arm.name == "ACK" && arm.fields[0] == PROTO_CFG_ARM_MS_DEFAULT);
  CHECK(rig.run_until_state(PROTO_STATE_READY, PROTO_CFG_ARM_MS_DEFAULT + 50));
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_ARM_EXPIRED);
  CHECK(is_nak(rig.request("FIRE"), "FIRE", PROTO_ERR_NOT_ARMED));
}

TEST(fire_pulses_the_valve_for_valve_ms_and_reports_the_shot) {
  SimRig rig;
  CHECK(set(rig, PROTO_CFG_VALVE_PIN, 8));
  CHECK(set(rig, PROTO_CFG_VALVE_MS, 150));
  CHECK(ready_at(rig, 10000));
  rig.request("ARM");
  rig.take();
  rig.feed(rig.encode("FIRE", {}));
  CHECK(board.valve_open);
  std::vector<Frame> f = rig.take();
  CHECK_EQ(f.size(), 3);
  CHECK(f[0].name == "ACK" && f[0].fields[0] == 1 && f[0].fields[1] == 150);
  CHECK(f[1].name == "STATE" && f[1].fields[0] == PROTO_STATE_FIRE);
  CHECK(f[2].name == "SHOT" && f[2].fields[0] == 1 && f[2].fields[1] == 10000);
  CHECK(labs(f[2].fields[2] - 10000) <= 200 && labs(f[2].fields[3] - 10000) <= 200);
  int open_ms = 0;
  while (board.valve_open && open_ms < 1000) {
    rig.run_ms(1);
    open_ms++;
  }
  CHECK(open_ms >= 150 && open_ms <= 152);
  CHECK_EQ(rig.last_event("STATE").fields[0], PROTO_STATE_READY);
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_SHOT_DONE);
}

// READY at 10 Hz with a valve on D8 open for valve_ms, ARMED, then FIRE sent: the valve is open.
static bool fired(SimRig &rig, int32_t valve_ms) {
  if (!set(rig, PROTO_CFG_VALVE_PIN, 8) || !set(rig, PROTO_CFG_VALVE_MS, valve_ms)) return false;
  if (!ready_at(rig, 10000) || rig.request("ARM").name != "ACK") return false;
  return rig.request("FIRE").name == "ACK" && board.valve_open;
}

// Milliseconds until the valve shuts (at most limit_ms).
static int ms_until_valve_shuts(SimRig &rig, int limit_ms) {
  int ms = 0;
  for (; board.valve_open && ms < limit_ms; ms++) rig.run_ms(1);
  return ms;
}

TEST(stop_during_fire_ramps_the_motors_down_and_lets_the_pulse_end_on_time) {
  SimRig rig;
  CHECK(fired(rig, 150));
  rig.run_ms(50);
  int32_t duty_before = board.duty_ppm[0];
  Frame stop = rig.request("STOP");
  CHECK(stop.name == "ACK" && stop.fields[0] == PROTO_STATE_IDLE);
  CHECK(board.valve_open);
  rig.run_ms(8);
  CHECK(board.duty_ppm[0] > 0 && board.duty_ppm[0] < duty_before);  // ramping, not cut
  CHECK(board.valve_open);
  int rest = ms_until_valve_shuts(rig, 1000);
  CHECK(rest >= 150 - 58 && rest <= 150 - 58 + 2);
  CHECK_EQ(rig.last_event("STATE").fields[0], PROTO_STATE_IDLE);  // no SHOT_DONE after the STOP
  CHECK_EQ(rig.status()[PROTO_REC_STATUS_STATE], PROTO_STATE_IDLE);
}

TEST(config_stays_locked_while_the_valve_is_open) {
  SimRig rig;
  CHECK(fired(rig, 1000));
  rig.request("STOP");
  rig.run_ms(400);  // the motors have ramped down; the valve is still open
  CHECK_EQ(board.duty_ppm[0], 0);
  CHECK(board.valve_open);
  CHECK(is_nak(rig.request("CFG_SET", {PROTO_CFG_VALVE_PIN, 0}), "CFG_SET", PROTO_ERR_WRONG_STATE));
  ms_until_valve_shuts(rig, 1000);
  CHECK(set(rig, PROTO_CFG_VALVE_PIN, 0));
}

TEST(estop_during_fire_shuts_the_valve_at_once) {
  SimRig rig;
  CHECK(fired(rig, 150));
  rig.run_ms(50);
  rig.feed(std::string(1, (char)PROTO_ESTOP_BYTE));
  CHECK(!board.valve_open);  // in the byte handler
  CHECK(board.duty_ppm[0] == 0 && board.duty_ppm[1] == 0);
  CHECK_EQ(rig.last_event("STATE").fields[0], PROTO_STATE_ESTOP);
}

TEST(lease_expiry_during_fire_shuts_the_valve_with_the_motors) {
  SimRig rig;
  CHECK(set(rig, PROTO_CFG_LEASE_MS, 500));
  CHECK(fired(rig, 2000));
  rig.keepalive = false;
  CHECK(ms_until_valve_shuts(rig, 2000) <= 501);
  CHECK(board.duty_ppm[0] == 0 && board.duty_ppm[1] == 0);
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_LEASE_EXPIRED);
}

TEST(fire_without_a_valve_tells_the_operator_to_open_it) {
  SimRig rig;
  CHECK(ready_at(rig, 4000));
  rig.request("ARM");
  Frame fire = rig.request("FIRE");
  CHECK(fire.name == "ACK" && fire.fields[1] == 0);
  CHECK_EQ(rig.last_event("SHOT").fields[4], 0);
  CHECK(!board.valve_open);
  CHECK(!rig.run_until_state(PROTO_STATE_READY, PROTO_MANUAL_FIRE_MS - 20));
  CHECK(rig.run_until_state(PROTO_STATE_READY, 40));
}

TEST(lease_expiry_stops_the_motors_never_before_lease_ms) {
  SimRig rig;
  rig.keepalive = false;
  std::string spin = rig.encode("SPIN", {10000});
  rig.run_ms(3);
  rig.step_us(300);  // the frame ends between two polls, off the millisecond grid
  rig.feed(spin);
  uint64_t last_frame = rig.now_us;
  rig.run_ms(PROTO_CFG_LEASE_MS_DEFAULT - 10);
  CHECK(board.duty_ppm[0] > 0);
  while (board.duty_ppm[0] != 0 && rig.now_us - last_frame < 2000000) rig.step_us(100);
  uint64_t stopped_us = rig.now_us - last_frame;
  CHECK(stopped_us > PROTO_CFG_LEASE_MS_DEFAULT * 1000ull);          // never early
  CHECK(stopped_us <= PROTO_CFG_LEASE_MS_DEFAULT * 1000ull + 1000);  // within one poll after
  CHECK_EQ(board.duty_ppm[1], 0);
  Frame state = rig.last_event("STATE");
  CHECK(state.fields[0] == PROTO_STATE_IDLE && state.fields[2] == PROTO_REASON_LEASE_EXPIRED);
  rig.feed(spin);  // a host back from the dead resends its old frame: a new request, run again
  rig.run_ms(10);
  CHECK(board.duty_ppm[0] > 0);
  CHECK_EQ(rig.request("COUNTERS").fields[PROTO_REPLY_COUNTERS_LEASE_EXPIRIES], 1);
}

TEST(only_the_host_that_commanded_motion_renews_the_lease) {
  SimRig rig;
  rig.keepalive = false;
  CHECK(rig.request("SPIN", {10000}).name == "ACK");  // the lease goes to token 4242
  uint64_t commanded = rig.now_us;
  rig.run_ms(100);
  CHECK(board.duty_ppm[0] > 0);
  rig.lease_token = 777;  // a second program on the line: its PINGs and STATUS are answered only
  bool renewed = false;
  while (board.duty_ppm[0] != 0 && rig.now_us - commanded < 3000000) {
    Frame pong = rig.request("PING");
    CHECK(pong.name == "ACK");
    renewed = renewed || pong.fields[PROTO_REPLY_PING_RENEWED] != 0;
    CHECK(rig.request("STATUS").name == "ACK");
    rig.run_ms(200);
  }
  CHECK(!renewed);
  CHECK(rig.now_us - commanded <= PROTO_CFG_LEASE_MS_DEFAULT * 1000ull + 210000);
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_LEASE_EXPIRED);
  rig.lease_token = 4242;
  CHECK(rig.request("SPIN", {10000}).name == "ACK");  // the owner back: its PINGs renew
  CHECK_EQ(rig.request("PING").fields[PROTO_REPLY_PING_RENEWED], 1);
  Frame counters = rig.request("COUNTERS");
  CHECK_EQ(counters.fields[PROTO_REPLY_COUNTERS_LEASE_RENEWALS], 3);  // SPIN, SPIN, PING
}

TEST(lease_runs_out_only_after_lease_ms_exactly) {
  SimRig rig;
  rig.keepalive = false;
  rig.run_ms(2);
  rig.feed(rig.encode("SPIN", {10000}));  // on a poll instant: a poll falls exactly lease_ms later
  rig.run_ms(PROTO_CFG_LEASE_MS_DEFAULT);
  CHECK(board.duty_ppm[0] > 0);  // exactly lease_ms of silence: still within the lease
  rig.run_ms(1);
  CHECK_EQ(board.duty_ppm[0], 0);
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_LEASE_EXPIRED);
}

// A bounce reads as RIG_SPEED_MAX_MHZ for one tick: the PI's sums stay in 32 bits (UBSan would
// abort this test), one tick is too short for OVERSPEED, and the control recovers. It does cost
// a DRIFT: the integrator takes one tick's worth of a -96 Hz error.
TEST(an_encoder_bounce_at_speed_neither_overflows_nor_latches) {
  SimRig rig;
  CHECK(ready_at(rig, 4000));  // an edge every 12.5 ms, three control ticks apart
  rig.run_ms(500);
  uint16_t edges = rig.plant[0].encoder.edges;
  while (rig.plant[0].encoder.edges == edges) rig.step_us(100);
  rig.step_us(4100);             // a tick has read that edge; the next one is 8 ms away
  rig.plant[0].encoder.edges++;  // a bounce 4 µs after it: 12.5 kHz taken at face value
  rig.plant[0].encoder.last_edge_us += 4;
  rig.clear_log();
  rig.run_ms(1000);
  CHECK(rig.events("FAULT").empty());
  std::vector<int32_t> s = rig.status();
  CHECK_EQ(s[PROTO_REC_STATUS_STATE], PROTO_STATE_READY);
  CHECK(labs(s[PROTO_REC_STATUS_MEAS_A_MHZ] - 4000) <= 80);
}

TEST(lost_encoder_latches_until_clear) {
  SimRig rig;
  CHECK(ready_at(rig, 10000));
  rig.plant[0].encoder_unplugged = true;
  CHECK(rig.run_until_state(PROTO_STATE_FAULT, PROTO_CFG_STALL_MS_DEFAULT + 50));
  Frame fault = rig.last_event("FAULT");
  CHECK_EQ(fault.fields[0], PROTO_FAULT_ENCODER_A);
  CHECK_EQ(fault.fields[1], 0);
  CHECK(board.duty_ppm[0] == 0 && board.duty_ppm[1] == 0);
  CHECK(is_nak(rig.request("SPIN", {10000}), "SPIN", PROTO_ERR_FAULT_LATCHED));
  rig.run_ms(1000);
  CHECK_EQ(rig.status()[PROTO_REC_STATUS_STATE], PROTO_STATE_FAULT);
  Frame clear = rig.request("CLEAR");
  CHECK(clear.name == "ACK" && clear.fields[0] == PROTO_STATE_FAULT &&
        clear.fields[1] == PROTO_FAULT_ENCODER_A);
  CHECK_EQ(rig.last_event("STATE").fields[2], PROTO_REASON_CLEARED);
  rig.plant[0].encoder_unplugged = false;
  CHECK(ready_at(rig, 10000));
}

TEST(shaft_that_never_turns_is_a_stall) {
  SimRig rig;
  rig.plant[1].locked = true;
  rig.request("SPIN", {10000});
  CHECK(rig.run_until_state(PROTO_STATE_FAULT, PROTO_CFG_STALL_MS_DEFAULT + 200));
  Frame fault = rig.last_event("FAULT");
  CHECK_EQ(fault.fields[0], PROTO_FAULT_STALL_B);
  CHECK_EQ(fault.fields[1], 1);
  CHECK(labs(fault.fields[2]) > 300);  // the duty it was driven at (permille, B's own frame)
}

TEST(overspeed_latches) {
  SimRig rig;
  CHECK(set(rig, PROTO_CFG_MAX_MHZ, 5000));
  CHECK(is_nak(rig.request("SPIN", {6000}), "SPIN", PROTO_ERR_OUT_OF_RANGE));
  CHECK(rig.request("MOTOR", {0, 400}).name == "ACK");
  CHECK_EQ(rig.last_event("STATE").fields[0], PROTO_STATE_MANUAL);
  CHECK(rig.run_until_state(PROTO_STATE_FAULT, 3000));
  Frame fault = rig.last_event("FAULT");
  CHECK_EQ(fault.fields[0], PROTO_FAULT_OVERSPEED_A);
  CHECK(fault.fields[2] > 5000 && fault.fields[2] < 6000);
}

TEST(spin_up_timeout_latches_when_the_target_is_out_of_reach) {
  SimRig rig;
  CHECK(set(rig, PROTO_CFG_SPINUP_TIMEOUT_MS, 1500));
  rig.plant[0].supply = rig.plant[1].supply = 0.5;  // at most ~12 Hz
  uint64_t start = rig.now_us;
  rig.request("SPIN", {16000});
  CHECK(rig.run_until_state(PROTO_STATE_FAULT, 2000));
  CHECK(rig.now_us - start >= 1500000);
  Frame fault = rig.last_event("FAULT");
  CHECK_EQ(fault.fields[0], PROTO_FAULT_SPINUP_TIMEOUT);
  CHECK_EQ(fault.fields[1], -1);
  CHECK(fault.fields[2] > 3000);
}

TEST(stop_ramps_down_and_manual_duty_ramps_up) {
  SimRig rig;
  CHECK(ready_at(rig, 10000));
  size_t before = board.duty_log[0].size();
  Frame stop = rig.request("STOP");
  CHECK(stop.name == "ACK" && stop.fields[0] == PROTO_STATE_IDLE);
  rig.run_ms(300);
  const std::vector<int32_t> &log = board.duty_log[0];
  CHECK(log.back() == 0);
  int intermediate = 0;
  for (size_t i = before; i < log.size(); i++) intermediate += log[i] > 0 && log[i] < 400000;
  CHECK(intermediate >= 5);  // slew-limited, not cut
  CHECK(rig.request("MOTOR", {1, -300}).name == "ACK");
  rig.run_ms(20);
  CHECK(board.duty_ppm[1] < 0 && board.duty_ppm[1] > -300000);
  rig.run_ms(200);
  CHECK_EQ(board.duty_ppm[1], -300000);
  CHECK_EQ(board.duty_ppm[0], 0);
}
