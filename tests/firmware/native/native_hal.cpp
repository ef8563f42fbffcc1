// The core's board interface over plain memory, for the native tests: what the core drove, sent and stored.
#include "native_hal.h"

#include <string.h>

#include "hal.h"

NativeBoard board;

void NativeBoard::reset() {
  duty_ppm[0] = duty_ppm[1] = 0;
  duty_log[0].clear();
  duty_log[1].clear();
  valve_pin = 0;
  valve_open = 0;
  tx.clear();
  tx_room = 4096;
  memset(eeprom, 0xFF, sizeof eeprom);
  eeprom_busy_polls = 2;
  eeprom_busy_left = 0;
  eeprom_writes = 0;
  rx_dropped = loop_overruns = 0;
}

void hal_motor_write(uint8_t motor, int32_t duty_ppm) {
  board.duty_ppm[motor] = duty_ppm;
  board.duty_log[motor].push_back(duty_ppm);
}

void hal_valve_config(uint8_t pin) {
  board.valve_pin = pin;
  board.valve_open = 0;
}

void hal_valve_write(uint8_t open) {
  board.valve_open = board.valve_pin ? open : 0;
}

uint16_t hal_tx_room(void) {
  return board.tx_room;
}

void hal_tx_write(const char *data, uint8_t n) {
  board.tx.append(data, n);
}

uint8_t hal_eeprom_read(uint16_t addr) {
  return board.eeprom[addr];
}

uint8_t hal_eeprom_busy(void) {
  if (board.eeprom_busy_left > 0) {
    board.eeprom_busy_left--;
    return 1;
  }
  return 0;
}

void hal_eeprom_write(uint16_t addr, uint8_t value) {
  board.eeprom[addr] = value;
  board.eeprom_writes++;
  board.eeprom_busy_left = board.eeprom_busy_polls;
}

uint32_t hal_rx_dropped(void) {
  return board.rx_dropped;
}
uint32_t hal_loop_overruns(void) {
  return board.loop_overruns;
}
