// Encoder inputs: rising edges on D2 (INT0, motor A) and D3 (INT1, motor B), counted and
// timestamped with micros() (4 µs steps) in the interrupt; the speed maths runs in the core.
// Own INT0/INT1 vectors rather than attachInterrupt: no call through a pointer, so the
// timestamp is taken a few cycles after the edge, and less flash.
#include <Arduino.h>

#include "board.h"
#include "fw_defaults.h"

static_assert(RIG_PIN_ENC_A == 2 && RIG_PIN_ENC_B == 3, "encoders are on INT0/INT1");

namespace {
volatile uint16_t edges[RIG_MOTORS];
volatile uint32_t last_edge_us[RIG_MOTORS];
}  // namespace

ISR(INT0_vect) {
  last_edge_us[RIG_MOTOR_A] = micros();
  edges[RIG_MOTOR_A]++;
}

ISR(INT1_vect) {
  last_edge_us[RIG_MOTOR_B] = micros();
  edges[RIG_MOTOR_B]++;
}

void encoders_init(void) {
  DDRD &= (uint8_t) ~(_BV(PD2) | _BV(PD3));
  PORTD |= _BV(PD2) | _BV(PD3);  // pull-ups: an unplugged encoder reads high, never floats
  EICRA = _BV(ISC01) | _BV(ISC00) | _BV(ISC11) | _BV(ISC10);  // rising edges
  EIFR = _BV(INTF0) | _BV(INTF1);
  EIMSK = _BV(INT0) | _BV(INT1);
}

void encoders_snapshot(EncoderSnapshot snaps[RIG_MOTORS]) {
  uint8_t sreg = SREG;
  cli();
  for (uint8_t m = 0; m < RIG_MOTORS; m++) {
    snaps[m].edges = edges[m];
    snaps[m].last_edge_us = last_edge_us[m];
  }
  SREG = sreg;
}
