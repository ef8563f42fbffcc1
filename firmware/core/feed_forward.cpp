// Feed-forward map of one motor: the duty that holds a speed, per direction, and its inverse.
//
// A DC motor behind an H-bridge turns at ω_ss = ω_nl · (d − d0) / (1 − d0) for duty d above the
// static-friction duty d0 (no load), i.e. d = d0 + s·ω with slope s = (1 − d0) / ω_nl. Units:
//   duty [ppm] = offset [‰] · 1000 + slope [0.01 ‰/Hz] · f [mHz] / 100
//   (slope · f is in 1e-5 ‰ = 0.01 ppm). Forward and reverse have their own d0 and s.
// The inverse, f = (|d| − d0) · 100 / slope, is the open-loop speed estimate.
#include "feed_forward.h"

#include "int_math.h"

int32_t FeedForward::duty_ppm(int32_t target_mhz) const {
  if (target_mhz == 0) return 0;
  bool rev = target_mhz < 0;
  uint32_t slope = rev ? slope_rev : slope_fwd;
  int32_t duty = offset_ppm(rev) + (int32_t)(slope * (uint32_t)magnitude(target_mhz) / 100);
  return negate_if(rev, duty);
}

int32_t FeedForward::speed_mhz(int32_t duty_ppm) const {
  bool rev = duty_ppm < 0;
  uint32_t slope = rev ? slope_rev : slope_fwd;
  int32_t above = magnitude(duty_ppm) - offset_ppm(rev);
  if (above <= 0 || slope == 0) return 0;
  return negate_if(rev, (int32_t)((uint32_t)above * 100 / slope));
}
