// Shaft speed from encoder edge timestamps, averaged over the edges of each control period.
//
//   f [mHz] = n · (1e9 / ppr) / Δt [µs]
//
// n edges lie between the reference edge (the newest edge of an earlier period) and the newest
// edge now, Δt apart. Both ends are edges, so the timebase resolution q (4 µs for the Uno's
// micros()) enters once per measurement, not once per edge: relative resolution q / Δt. At 16 Hz
// with 20 ppr an edge comes every 3125 µs, so even one edge per period resolves 0.13 %, and a
// period with several edges averages them.
// Edges closer together than RIG_SPEED_MAX_MHZ allows (a bounce, noise) read as that speed:
// with F = ceil((1e9 / ppr) / RIG_SPEED_MAX_MHZ), n edges in Δt > n · F µs are below the cap (a
// multiply, not a division, decides), and n edges in less time read as the cap.
// A period without an edge keeps the last estimate but caps it: the shaft cannot be faster than
// one edge in the time since the last one, f <= (1e9 / ppr) / quiet. A stopping shaft so decays
// smoothly, and after RIG_ENC_TIMEOUT_US without an edge the speed is 0 and the reference dropped.
#include "speed_estimator.h"

#include "fw_defaults.h"

void SpeedEstimator::reset(uint8_t ppr) {
  mhz_us_per_edge_ = ppr ? 1000000000UL / ppr : 0;
  fastest_us_per_edge_ = (mhz_us_per_edge_ + RIG_SPEED_MAX_MHZ - 1) / RIG_SPEED_MAX_MHZ;
  ref_us_ = 0;
  ref_edges_ = 0;
  primed_ = 0;
  have_ref_ = 0;
  fresh_ = 0;
  speed_mhz_ = 0;
}

uint32_t SpeedEstimator::operator()(const EncoderSnapshot &snap, uint32_t now_us) {
  if (!primed_) {
    ref_edges_ = snap.edges;
    primed_ = 1;
  }
  uint16_t n = (uint16_t)(snap.edges - ref_edges_);
  fresh_ = n != 0;
  if (n && have_ref_) {
    uint32_t dt = snap.last_edge_us - ref_us_;
    if (dt >= RIG_ENC_TIMEOUT_US) {
      speed_mhz_ = 0;  // the edges straddle a standstill: the next period measures afresh
    } else if (dt <= (uint32_t)n * fastest_us_per_edge_) {
      speed_mhz_ = RIG_SPEED_MAX_MHZ;  // also n edges within one micros() step (dt = 0)
    } else {
      // n·K/dt in 32 bits: with K = q·dt + r it is n·q + n·r/dt; n·q < RIG_SPEED_MAX_MHZ, and
      // n·r < n·dt < dt²/F <= (3e5)² / 40 < 2^32 (F >= 40 for any 8-bit ppr).
      uint32_t q = mhz_us_per_edge_ / dt, r = mhz_us_per_edge_ % dt;
      speed_mhz_ = (uint32_t)n * q + ((uint32_t)n * r) / dt;
    }
  }
  if (n) {
    ref_edges_ = snap.edges;
    ref_us_ = snap.last_edge_us;
    have_ref_ = 1;
    return speed_mhz_;
  }
  if (!have_ref_) return speed_mhz_ = 0;
  uint32_t quiet = now_us - ref_us_;
  if (quiet >= RIG_ENC_TIMEOUT_US) {
    have_ref_ = 0;
    return speed_mhz_ = 0;
  }
  if (quiet) {
    uint32_t cap = mhz_us_per_edge_ / quiet;
    if (speed_mhz_ > cap) speed_mhz_ = cap;
  }
  return speed_mhz_;
}
