// Motor outputs of the L298N: Timer1 fast PWM on ENA (D9, OC1A) and ENB (D10, OC1B), IN pins.
//
// Mode 14 (fast PWM, TOP = ICR1 = RIG_PWM_TOP): 16 MHz / 800 = 20 kHz, above hearing, with 800
// duty steps (0.125 %): analogWrite's 8 bits (0.4 % steps) are too coarse for 0.5 % speed
// accuracy. Duty 0 disconnects the compare output (pin low: EN low, the shaft coasts); a
// direction change happens only there: EN low, IN pins switched, then PWM on again.
#include <avr/io.h>

#include "board.h"
#include "fw_defaults.h"
#include "hal.h"

static_assert(RIG_PIN_IN1 == 7 && RIG_PIN_IN2 == 6 && RIG_PIN_IN3 == 5 && RIG_PIN_IN4 == 4,
              "IN1..IN4 are PD7..PD4");

namespace {

struct Bridge {
  uint8_t in_fwd, in_rev;  // PORTD bits: IN1/IN2 (A) or IN3/IN4 (B); fwd high = positive duty
  uint8_t com_bit;         // COM1A1 / COM1B1 in TCCR1A
};

const Bridge BRIDGES[RIG_MOTORS] = {
    {_BV(PD7), _BV(PD6), _BV(COM1A1)},
    {_BV(PD5), _BV(PD4), _BV(COM1B1)},
};
int8_t direction[RIG_MOTORS];  // what the IN pins are set to: +1, -1, 0 (both low)

}  // namespace

void motor_pwm_init(void) {
  TCCR1A = _BV(WGM11);  // compare outputs disconnected: ENA/ENB stay low (set up in .init3)
  TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS10);
  ICR1 = RIG_PWM_TOP;
  OCR1A = OCR1B = 0;
  TCNT1 = 0;
}

void hal_motor_write(uint8_t motor, int32_t duty_ppm) {
  const Bridge &b = BRIDGES[motor];
  uint32_t mag = (uint32_t)(duty_ppm < 0 ? -duty_ppm : duty_ppm);
  if (mag > (uint32_t)RIG_DUTY_FULL) mag = RIG_DUTY_FULL;
  uint16_t ocr = (uint16_t)((mag * RIG_PWM_TOP + RIG_DUTY_FULL / 2) / RIG_DUTY_FULL);
  int8_t dir = ocr == 0 ? 0 : (duty_ppm > 0 ? 1 : -1);
  if (dir != direction[motor]) {
    TCCR1A &= (uint8_t)~b.com_bit;  // EN low first
    uint8_t in = dir > 0 ? b.in_fwd : (dir < 0 ? b.in_rev : 0);
    PORTD = (uint8_t)((PORTD & ~(b.in_fwd | b.in_rev)) | in);
    direction[motor] = dir;
  }
  if (!dir) return;
  if (motor == RIG_MOTOR_A)
    OCR1A = ocr;
  else
    OCR1B = ocr;
  TCCR1A |= b.com_bit;
}
