// Output slew limit with a zero crossing: the duty moves a bounded step per tick and stops at 0
// for one tick before it changes sign, so the H-bridge never reverses at non-zero duty.
//
// A goal on the other side of zero is first replaced by 0; the output lands on exactly 0 (the
// board layer then opens the bridge), and only the next tick starts the other direction (the
// board switches the IN pins before it enables PWM again).
#include "slew_limiter.h"

int32_t SlewLimiter::operator()(int32_t goal_ppm, int32_t step_ppm) {
  int32_t goal = goal_ppm;
  if ((out_ > 0 && goal < 0) || (out_ < 0 && goal > 0)) goal = 0;
  int32_t delta = goal - out_;
  if (delta > step_ppm) delta = step_ppm;
  if (delta < -step_ppm) delta = -step_ppm;
  out_ += delta;
  cut_ = out_ < goal_ppm ? 1 : (out_ > goal_ppm ? -1 : 0);
  return out_;
}
