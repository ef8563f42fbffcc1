// Output slew limit with a zero crossing: the duty moves a bounded step per tick and stops at 0
// for one tick before it changes sign, so the H-bridge never reverses at non-zero duty.
#ifndef SLEW_LIMITER_H
#define SLEW_LIMITER_H

#include <stdint.h>

class SlewLimiter {
 public:
  void reset() {
    out_ = 0;
    cut_ = 0;
  }

  // Moves towards goal_ppm by at most step_ppm; returns the new output.
  int32_t operator()(int32_t goal_ppm, int32_t step_ppm);

  int32_t output() const { return out_; }
  // +1 if the last call stayed below its goal, -1 if above, 0 if it reached it.
  int8_t cut() const { return cut_; }

 private:
  int32_t out_;
  int8_t cut_;
};

#endif
