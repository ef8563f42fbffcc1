// Small integer helpers of the control code: sign handling without a 32-bit multiply on the AVR.
#ifndef INT_MATH_H
#define INT_MATH_H

#include <stdint.h>

static inline int32_t magnitude(int32_t v) {
  return v < 0 ? -v : v;
}
static inline int32_t negate_if(bool negate, int32_t v) {
  return negate ? -v : v;
}

#endif
