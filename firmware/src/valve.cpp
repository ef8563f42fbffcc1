// Valve output on its configured pin (0 = no valve): driven low except during a FIRE pulse.
// The pins config_store accepts are D8, D11, D12 (PB0, PB3, PB4) and A0..A5 (D14..D19, PC0..PC5);
// they are mapped to their port here rather than through digitalWrite's tables, to save flash.
#include <avr/io.h>

#include "hal.h"

namespace {

volatile uint8_t *valve_port;  // PORTB or PORTC; null = no valve
uint8_t valve_mask;

void release(void) {
  if (!valve_port) return;
  *valve_port &= (uint8_t)~valve_mask;
  (valve_port == &PORTB ? DDRB : DDRC) &= (uint8_t)~valve_mask;  // input: the driver's pull-down keeps it shut
}

}  // namespace

void hal_valve_config(uint8_t pin) {
  release();
  valve_port = 0;
  if (pin >= 8 && pin <= 13) {
    valve_port = &PORTB;
    valve_mask = (uint8_t)_BV(pin - 8);
    DDRB |= valve_mask;
  } else if (pin >= 14 && pin <= 19) {
    valve_port = &PORTC;
    valve_mask = (uint8_t)_BV(pin - 14);
    DDRC |= valve_mask;
  }
  hal_valve_write(0);
}

void hal_valve_write(uint8_t open) {
  if (!valve_port) return;
  if (open) *valve_port |= valve_mask;
  else *valve_port &= (uint8_t)~valve_mask;
}
