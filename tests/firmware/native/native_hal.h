// The core's board interface over plain memory, for the native tests: what the core drove, sent and stored.
#ifndef NATIVE_HAL_H
#define NATIVE_HAL_H

#include <stdint.h>

#include <string>
#include <vector>

struct NativeBoard {
  int32_t duty_ppm[2];               // last hal_motor_write per motor
  std::vector<int32_t> duty_log[2];  // every write, in order
  uint8_t valve_pin;
  uint8_t valve_open;
  std::string tx;    // bytes the core sent
  uint16_t tx_room;  // what hal_tx_room reports
  uint8_t eeprom[1024];
  int eeprom_busy_polls;  // a write keeps the EEPROM busy for this many polls
  int eeprom_busy_left;
  uint32_t eeprom_writes;
  uint32_t rx_dropped, loop_overruns;

  void reset();  // blank EEPROM, empty logs
};

extern NativeBoard board;

#endif
