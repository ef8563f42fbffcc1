// Feed-forward map of one motor: the duty that holds a speed, per direction, and its inverse.
#ifndef FEED_FORWARD_H
#define FEED_FORWARD_H

#include <stdint.h>

struct FeedForward {
  // Config units: offsets in permille, slopes in 0.01 permille per Hz.
  uint16_t offset_fwd_pm, slope_fwd, offset_rev_pm, slope_rev;

  // Duty (ppm, signed like the target, at most full scale) that holds target_mhz in the motor's
  // own frame; 0 for 0.
  int32_t duty_ppm(int32_t target_mhz) const;
  // Speed (mHz, signed like the duty, at most RIG_SPEED_MAX_MHZ) the map predicts for a duty:
  // the open-loop estimate.
  int32_t speed_mhz(int32_t duty_ppm) const;
  // Duty below which the shaft does not turn, forward or in reverse.
  int32_t offset_ppm(bool rev) const { return (int32_t)(rev ? offset_rev_pm : offset_fwd_pm) * 1000; }
};

#endif
