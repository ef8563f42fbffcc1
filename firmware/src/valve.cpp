// Valve output on its configured pin (0 = no valve): driven low except during a FIRE pulse.
// The pins config_store accepts are D8, D11, D12 (PB0, PB3, PB4) and A0..A5 (D14..D19, PC0..PC5);
// they are mapped to their port here rather than through digitalWrite's tables, to save flash.
#include <avr/io.h>

#include "hal.h"

// On the ATmega328P each port's direction register sits right below its output register.
static_assert(&DDRB == &PORTB - 1 && &DDRC == &PORTC - 1, "DDRx is at PORTx - 1");

namespace {

volatile uint8_t *valve_port;  // PORTB or PORTC; null = no valve
uint8_t valve_mask;

}  // namespace

void hal_valve_config(uint8_t pin) {
  if (valve_port) {  // the old pin: low, then an input (the driver's pull-down keeps it shut)
    *valve_port &= (uint8_t)~valve_mask;
    valve_port[-1] &= (uint8_t)~valve_mask;
  }
  valve_port = 0;
  if (pin < 8 || pin > 19) return;
  valve_port = pin < 14 ? &PORTB : &PORTC;
  valve_mask = (uint8_t)(1 << (pin < 14 ? pin - 8 : pin - 14));
  *valve_port &= (uint8_t)~valve_mask;  // low first, then an output: no glitch high
  valve_port[-1] |= valve_mask;
}

void hal_valve_write(uint8_t open) {
  if (!valve_port) return;
  if (open)
    *valve_port |= valve_mask;
  else
    *valve_port &= (uint8_t)~valve_mask;
}
