// Speed PI controller with setpoint weighting and clamping anti-windup, in integer units.
#ifndef PI_CONTROLLER_H
#define PI_CONTROLLER_H

#include <stdint.h>

class PiController {
 public:
  // Config units: kp permille/Hz, ki permille/(Hz·s), setpoint weight b in permille.
  uint16_t kp, ki, b_pm;

  void reset() {
    integral_ = 0;
    pinned_ = 0;
  }

  // One tick at RIG_TICK_HZ: duty (ppm) = ff + P + I, clamped to [lo, hi]. cut = the sign of
  // the change the stage downstream (slew limit) refused last tick, or 0; no windup against it.
  int32_t operator()(int32_t target_mhz, int32_t speed_mhz, int32_t ff_ppm, int32_t lo, int32_t hi,
                     int8_t cut);

  int32_t integral_ppm() const;

 private:
  int32_t integral_;  // Σ ki·e over the ticks, in ppm · RIG_TICK_HZ
  int8_t pinned_;     // +1 / -1: the last output sat at hi / lo
};

#endif
