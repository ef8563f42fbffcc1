// EEPROM access for the core: byte reads, and writes started only when the EEPROM is idle,
// so a config save never stalls the loop (a byte takes 3.4 ms to program).
#include <avr/eeprom.h>

#include "hal.h"

uint8_t hal_eeprom_read(uint16_t addr) {
  return eeprom_read_byte((const uint8_t *)addr);
}

uint8_t hal_eeprom_busy(void) {
  return !eeprom_is_ready();
}

void hal_eeprom_write(uint16_t addr, uint8_t value) {
  eeprom_write_byte((uint8_t *)addr, value);
}
