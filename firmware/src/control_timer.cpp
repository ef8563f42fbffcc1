// The control tick: Timer2 in CTC mode interrupts at RIG_TICK_HZ; the work runs in loop().
//
// 16 MHz / 256 / 250 = 250 Hz (OCR2A = 249). The interrupt only counts, so it never holds off
// the UART's receive interrupt (a byte every 87 µs at 115200). A tick counts as an overrun
// when loop() picks it up late: a whole tick missed, or more than half a period after it fell due.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "board.h"
#include "fw_defaults.h"
#include "hal.h"

#define TICK_OCR (F_CPU / 256 / RIG_TICK_HZ - 1)
static_assert(TICK_OCR <= 255 && (F_CPU / 256) % RIG_TICK_HZ == 0, "Timer2 cannot make RIG_TICK_HZ");

namespace {
volatile uint8_t pending;
uint32_t overruns;
}  // namespace

ISR(TIMER2_COMPA_vect) {
  pending++;
}

void control_timer_init(void) {
  TCCR2A = _BV(WGM21);             // CTC, TOP = OCR2A
  TCCR2B = _BV(CS22) | _BV(CS21);  // clk / 256
  OCR2A = TICK_OCR;
  TCNT2 = 0;
  TIMSK2 = _BV(OCIE2A);
}

uint8_t control_timer_take(void) {
  uint8_t n, late;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {  // the count and the timer's phase from the same instant
    n = pending;
    pending = 0;
    late = TCNT2 > TICK_OCR / 2;
  }
  if (n > 1)
    overruns += n - 1;
  else if (n == 1 && late)
    overruns++;
  return n;
}

uint32_t hal_loop_overruns(void) {
  return overruns;
}
