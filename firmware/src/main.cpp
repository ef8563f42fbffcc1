// Arduino entry point of the spinrig firmware: peripherals up, then the core's loop.
//
// loop() drains the receive ring into the core (E-stop bytes act there, at once), lets the core
// poll its timers, and runs one control step per Timer2 tick. The watchdog is fed only after a
// control step: a stuck loop or a dead tick timer both end in a reset, motors off.
#include <Arduino.h>
#include <avr/wdt.h>

#include "board.h"
#include "core.h"
#include "fw_defaults.h"

void setup() {
  motor_pwm_init();
  uart_init(PROTO_BAUD);
  encoders_init();
  core_init(board_reset_flags, millis());
  control_timer_init();
  wdt_enable(RIG_WDT_TIMEOUT);
}

void loop() {
  // At most a ring's worth of bytes per pass: a flood of requests, each slower to answer than
  // to receive, must not starve the control tick (and with it the watchdog).
  int16_t byte;
  for (uint8_t n = 0; n < RIG_UART_RX_SIZE && (byte = uart_read()) >= 0; n++)
    core_rx_byte((uint8_t)byte, millis(), micros());
  core_poll(millis(), micros());
  if (control_timer_take()) {
    EncoderSnapshot snaps[RIG_MOTORS];
    encoders_snapshot(snaps);
    core_tick(millis(), micros(), snaps);
    wdt_reset();
  }
}
