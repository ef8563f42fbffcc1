// Native tests of the control building blocks: speed estimator, feed-forward, PI, slew limit.
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "feed_forward.h"
#include "fw_defaults.h"
#include "pi_controller.h"
#include "protocol_gen.h"
#include "slew_limiter.h"
#include "speed_estimator.h"

static const uint32_t TICK_US = 1000000 / RIG_TICK_HZ;

static PiController make_pi(uint16_t kp, uint16_t ki, uint16_t b_pm) {
  PiController pi;
  pi.kp = kp;
  pi.ki = ki;
  pi.b_pm = b_pm;
  pi.reset();
  return pi;
}

// Feeds an estimator edges of a shaft at hz (ppr edges/rev), micros() quantised to 4 µs, and
// returns the worst relative error once the first edges are in.
static double worst_error(double hz, int ppr, double seconds) {
  SpeedEstimator est;
  est.reset((uint8_t)ppr);
  EncoderSnapshot snap = {0, 0};
  double period_us = 1e6 / (hz * ppr), next_edge = 137.0;  // an arbitrary phase
  double worst = 0, settled_us = 100000 + 3 * period_us;   // two edges make the first estimate
  for (uint32_t now = TICK_US; now < seconds * 1e6; now += TICK_US) {
    while (next_edge <= now) {
      snap.edges++;
      snap.last_edge_us = (uint32_t)next_edge & ~3u;
      next_edge += period_us;
    }
    double got = est(snap, now) / 1000.0;
    if (now > settled_us) worst = fmax(worst, fabs(got - hz) / hz);
  }
  return worst;
}

TEST(estimator_resolves_16_hz_at_20_ppr_better_than_half_a_percent) {
  double worst = worst_error(16.0, 20, 2.0);
  CHECK(worst < 0.005);
}

TEST(estimator_is_accurate_over_the_spin_range) {
  CHECK(worst_error(0.5, 20, 3.0) < 0.005);
  CHECK(worst_error(4.0, 20, 2.0) < 0.005);
  CHECK(worst_error(10.0, 20, 2.0) < 0.005);
  CHECK(worst_error(40.0, 64, 2.0) < 0.005);  // several edges per tick, averaged
  CHECK(worst_error(5.0, 1, 5.0) < 0.005);    // one edge every 50 control periods
}

TEST(estimator_decays_and_reads_zero_when_pulses_stop) {
  SpeedEstimator est;
  est.reset(20);
  EncoderSnapshot snap = {0, 0};
  uint32_t now = 0;
  for (int i = 1; i <= 200; i++) {  // 10 Hz: an edge every 5 ms
    snap.edges++;
    snap.last_edge_us = i * 5000;
    now = snap.last_edge_us + 100;
    est(snap, now);
  }
  CHECK(labs((long)est.speed_mhz() - 10000) < 20);
  uint32_t stopped = snap.last_edge_us, previous = est.speed_mhz();
  for (now = stopped + TICK_US; now < stopped + RIG_ENC_TIMEOUT_US; now += TICK_US) {
    uint32_t v = est(snap, now);
    CHECK(v <= previous);                                 // never rises without an edge
    CHECK(v <= 1000000000UL / 20 / (now - stopped) + 1);  // at most one edge's worth since the last
    previous = v;
  }
  CHECK_EQ(est(snap, stopped + RIG_ENC_TIMEOUT_US + TICK_US), 0);
  CHECK(!est.fresh());
}

TEST(estimator_ignores_edges_counted_before_reset) {
  SpeedEstimator est;
  est.reset(20);
  EncoderSnapshot snap = {1234, 99000};
  CHECK_EQ(est(snap, 100000), 0);
  CHECK(!est.fresh());
  snap.edges++;
  snap.last_edge_us = 104000;
  CHECK_EQ(est(snap, 104100), 0);  // one edge: a reference, not yet a speed
  CHECK(est.fresh());
  snap.edges++;
  snap.last_edge_us = 109000;  // 5 ms later: 10 Hz
  CHECK_EQ(est(snap, 109100), 10000);
}

TEST(estimator_reads_an_edge_glitch_as_the_speed_cap) {
  SpeedEstimator est;
  est.reset(20);
  EncoderSnapshot snap = {0, 0};
  for (int i = 1; i <= 20; i++) {  // 10 Hz
    snap.edges++;
    snap.last_edge_us = i * 5000;
    est(snap, snap.last_edge_us + 100);
  }
  snap.edges++;  // a bounce 4 µs after the last edge: 12 500 Hz taken at face value
  snap.last_edge_us += 4;
  CHECK_EQ(est(snap, snap.last_edge_us + 100), RIG_SPEED_MAX_MHZ);
  snap.edges += 2;  // two edges within one micros() step
  CHECK_EQ(est(snap, snap.last_edge_us + 100), RIG_SPEED_MAX_MHZ);
  snap.edges++;  // the next real edge, 5 ms after the bounce
  snap.last_edge_us += 5000;
  CHECK_EQ(est(snap, snap.last_edge_us + 100), 10000);
  est.reset(1);  // one edge per turn: 1e9 mHz·µs per edge, the largest
  est(snap, snap.last_edge_us);
  snap.edges++;  // the reference edge
  snap.last_edge_us += 1000;
  est(snap, snap.last_edge_us);
  snap.edges += 60000;  // a burst of noise
  snap.last_edge_us += 1;
  CHECK_EQ(est(snap, snap.last_edge_us), RIG_SPEED_MAX_MHZ);
}

TEST(pi_stays_in_32_bits_at_the_largest_gains_and_errors) {
  // Under the native build's UBSan a signed overflow aborts the test.
  PiController pi = make_pi(PROTO_CFG_KP_MAX, PROTO_CFG_KI_MAX, PROTO_CFG_SP_WEIGHT_PM_MAX);
  for (int i = 0; i < 3 * RIG_TICK_HZ; i++) {
    int32_t up =
        pi(PROTO_CFG_MAX_MHZ_MAX, -RIG_SPEED_MAX_MHZ, RIG_DUTY_FULL, -RIG_DUTY_FULL, RIG_DUTY_FULL, 0);
    CHECK_EQ(up, RIG_DUTY_FULL);
  }
  pi.reset();
  for (int i = 0; i < 3 * RIG_TICK_HZ; i++) {
    int32_t down =
        pi(-PROTO_CFG_MAX_MHZ_MAX, RIG_SPEED_MAX_MHZ, -RIG_DUTY_FULL, -RIG_DUTY_FULL, RIG_DUTY_FULL, 0);
    CHECK_EQ(down, -RIG_DUTY_FULL);
  }
  CHECK(pi.integral_ppm() >= -RIG_DUTY_FULL);
}

TEST(feed_forward_never_asks_for_more_than_full_duty) {
  FeedForward steep = {60, 20000, 60, 20000};  // 200 ‰/Hz: full duty at 4.7 Hz
  CHECK_EQ(steep.duty_ppm(16000), RIG_DUTY_FULL);
  CHECK_EQ(steep.duty_ppm(-16000), -RIG_DUTY_FULL);
  CHECK_EQ(steep.duty_ppm(4000), 60000 + 800000);
  CHECK_EQ(steep.speed_mhz(RIG_DUTY_FULL), 4700);  // what full duty gives, by the map
  FeedForward shallow = {0, 1, 0, 1};  // 0.01 ‰/Hz: the map's inverse reads 100 kHz at full duty
  CHECK_EQ(shallow.speed_mhz(RIG_DUTY_FULL), RIG_SPEED_MAX_MHZ);
  CHECK_EQ(shallow.speed_mhz(-RIG_DUTY_FULL), -RIG_SPEED_MAX_MHZ);
}

TEST(feed_forward_maps_speed_to_duty_per_direction_and_back) {
  FeedForward ff = {60, 3760, 80, 4000};
  CHECK_EQ(ff.duty_ppm(0), 0);
  CHECK_EQ(ff.duty_ppm(10000), 60000 + 376000);
  CHECK_EQ(ff.duty_ppm(-10000), -(80000 + 400000));
  CHECK_EQ(ff.speed_mhz(436000), 10000);
  CHECK_EQ(ff.speed_mhz(-480000), -10000);
  CHECK_EQ(ff.speed_mhz(50000), 0);  // below the offset the shaft does not turn
}

TEST(slew_limiter_bounds_the_step_per_tick) {
  SlewLimiter slew;
  slew.reset();
  CHECK_EQ(slew(500000, 20000), 20000);
  CHECK_EQ(slew.cut(), 1);
  for (int i = 0; i < 30; i++) slew(500000, 20000);
  CHECK_EQ(slew.output(), 500000);
  CHECK_EQ(slew.cut(), 0);
  CHECK_EQ(slew(400000, 20000), 480000);
  CHECK_EQ(slew.cut(), -1);
}

TEST(slew_limiter_stops_at_zero_before_it_reverses) {
  SlewLimiter slew;
  slew.reset();
  for (int i = 0; i < 100; i++) slew(30000, 20000);
  int32_t previous = slew.output();
  bool saw_zero = false;
  for (int i = 0; i < 100; i++) {
    int32_t out = slew(-1000000, 20000);
    CHECK(!(previous > 0 && out < 0));  // no sign change without a 0 in between
    saw_zero = saw_zero || out == 0;
    previous = out;
  }
  CHECK(saw_zero);
  CHECK_EQ(slew.output(), -1000000);
}

// A first-order plant: the PI must remove any feed-forward error. With setpoint weight b the
// integral also carries kp·(1 − b)·target in steady state.
TEST(pi_removes_the_feed_forward_error_in_steady_state) {
  PiController pi = make_pi(80, 500, 500);
  double speed = 0;
  for (int i = 0; i < 10 * RIG_TICK_HZ; i++) {
    int32_t duty = pi(10000, (int32_t)speed, 436000 - 30000, 0, RIG_DUTY_FULL, 0);  // ff 30 ‰ short
    double target = 25.0 * (duty / 1e6 - 0.06) / 0.94 * 1000;
    speed += (target - speed) * (1.0 / RIG_TICK_HZ) / 0.25;
  }
  CHECK(fabs(speed - 10000) < 10);
  CHECK(labs(pi.integral_ppm() - (30000 + 80 * (10000 - 5000))) < 500);
}

TEST(pi_does_not_wind_up_while_the_output_is_pinned) {
  PiController pi = make_pi(80, 500, 1000);
  for (int i = 0; i < 5 * RIG_TICK_HZ; i++) pi(16000, 0, 650000, 0, RIG_DUTY_FULL, 0);  // stalled
  CHECK(pi.integral_ppm() <= 500 * 16000 / RIG_TICK_HZ);  // one tick's worth, then the output pins
  int32_t before = pi.integral_ppm();
  for (int i = 0; i < RIG_TICK_HZ; i++) pi(16000, 0, 650000, 0, RIG_DUTY_FULL, 1);  // slew-limited
  CHECK_EQ(pi.integral_ppm(), before);
}

TEST(pi_setpoint_weight_scales_the_proportional_kick) {
  PiController full = make_pi(80, 0, 1000), half = make_pi(80, 0, 500);
  CHECK_EQ(full(10000, 0, 0, -RIG_DUTY_FULL, RIG_DUTY_FULL, 0), 800000);
  CHECK_EQ(half(10000, 0, 0, -RIG_DUTY_FULL, RIG_DUTY_FULL, 0), 400000);
  CHECK_EQ(half(10000, 10000, 0, -RIG_DUTY_FULL, RIG_DUTY_FULL, 0), -400000);
}
