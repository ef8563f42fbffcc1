// The board interface the portable core calls: motor outputs, valve, serial TX, EEPROM.
// firmware/src implements it for the Uno; the native tests implement it over plain memory.
#ifndef HAL_H
#define HAL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Drive motor 0 (A) or 1 (B): signed duty in ppm of full scale, in the motor's own frame
// (+ = IN1 high / IN2 low). 0 opens the bridge (EN low: the shaft coasts). The core changes
// the sign only through 0, and the board sets the IN pins while EN is low.
void hal_motor_write(uint8_t motor, int32_t duty_ppm);

// Valve output: configure pin (0 = none; it is driven low), then switch it.
void hal_valve_config(uint8_t pin);
void hal_valve_write(uint8_t open);

// Serial TX: free room in the transmit queue, and queue n bytes (n <= room; never blocks).
uint16_t hal_tx_room(void);
void hal_tx_write(const char *data, uint8_t n);

// EEPROM: read a byte; busy while a write is in progress; start writing one byte (not busy).
uint8_t hal_eeprom_read(uint16_t addr);
uint8_t hal_eeprom_busy(void);
void hal_eeprom_write(uint16_t addr, uint8_t value);

// Health counters kept by the board: bytes lost to a full receive buffer, late control ticks.
uint32_t hal_rx_dropped(void);
uint32_t hal_loop_overruns(void);

#ifdef __cplusplus
}
#endif
#endif
