// Feed-forward map of one motor: the duty that holds a speed, per direction, and its inverse.
//
// A DC motor behind an H-bridge turns at ω_ss = ω_nl · (d − d0) / (1 − d0) for duty d above the
// static-friction duty d0 (no load), i.e. d = d0 + s·ω with slope s = (1 − d0) / ω_nl. Units:
//   duty [ppm] = offset [‰] · 1000 + slope [0.01 ‰/Hz] · f [mHz] / 100
//   (slope · f is in 1e-5 ‰ = 0.01 ppm). Forward and reverse have their own d0 and s.
// The inverse, f = (|d| − d0) · 100 / slope, is the open-loop speed estimate.
// A map can ask for more than full duty (a weak motor's steep slope at 16 Hz): the duty stops at
// full scale, and the estimate then says how fast that runs the shaft. Like a measured speed the
// estimate stops at RIG_SPEED_MAX_MHZ (a shallow slope). Products: 20000 · 40000 < 2^32.
#include "feed_forward.h"

#include "fw_defaults.h"
#include "int_math.h"

int32_t FeedForward::duty_ppm(int32_t target_mhz) const {
  if (target_mhz == 0) return 0;
  bool rev = target_mhz < 0;
  uint32_t slope = rev ? slope_rev : slope_fwd;
  int32_t duty = offset_ppm(rev) + (int32_t)(slope * (uint32_t)magnitude(target_mhz) / 100);
  return negate_if(rev, duty < RIG_DUTY_FULL ? duty : RIG_DUTY_FULL);
}

int32_t FeedForward::speed_mhz(int32_t duty_ppm) const {
  bool rev = duty_ppm < 0;
  uint32_t slope = rev ? slope_rev : slope_fwd;
  int32_t above = magnitude(duty_ppm) - offset_ppm(rev);
  if (above <= 0 || slope == 0) return 0;
  uint32_t speed = (uint32_t)above * 100 / slope;
  return negate_if(rev, speed < (uint32_t)RIG_SPEED_MAX_MHZ ? (int32_t)speed : RIG_SPEED_MAX_MHZ);
}
