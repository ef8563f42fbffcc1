// The Uno's board layer as the main loop sees it: init of each peripheral, RX, ticks, encoders.
// (What the portable core calls is in core/hal.h; the board implements both.)
#ifndef BOARD_H
#define BOARD_H

#include <stdint.h>

#include "speed_estimator.h"

extern uint8_t board_reset_flags;  // MCUSR at reset (or as optiboot handed it over in r2)

void motor_pwm_init(void);
void encoders_init(void);
void encoders_snapshot(EncoderSnapshot snaps[2]);
void control_timer_init(void);
uint8_t control_timer_take(void);  // ticks since the last call (more than 1 = overrun, counted)
void uart_init(uint32_t baud);
int16_t uart_read(void);  // next received byte, or -1

#endif
