// Every compile-time default of the spinrig firmware in one place: pins, timing, limits, layout.
// Config keys (gains, tolerances, lease ...) are NOT here: their ranges and defaults come from
// protocol/spec.toml through the generated protocol_gen.h, and live in EEPROM at run time.
#ifndef FW_DEFAULTS_H
#define FW_DEFAULTS_H

#define FW_VERSION_MAJOR 1
#define FW_VERSION_MINOR 0
#define FW_VERSION_PATCH 0

#define RIG_MOTORS 2
#define RIG_MOTOR_A 0
#define RIG_MOTOR_B 1

// ---- control loop
#define RIG_TICK_HZ 250                   // control rate; the Uno's Timer2 divides 16 MHz / 256 / 250
#define RIG_TICK_MS (1000 / RIG_TICK_HZ)  // whole milliseconds per tick (checked in motor_channel.cpp)
#define RIG_DUTY_FULL 1000000L            // duty unit inside the firmware: ppm of full scale (wire: permille)

// ---- speed measurement (single-channel encoders, rising edges)
#define RIG_ENC_TIMEOUT_US 300000UL  // no edge for this long reads as 0 Hz (20 ppr: below 0.17 Hz)
// Speeds above this read as this (an edge bounce, noise on the line): 4x any shaft of the rig
// (25 Hz no-load), the wire's meas_*_mhz range, and the bound that keeps the PI's products in
// 32 bits (pi_controller.cpp).
#define RIG_SPEED_MAX_MHZ 100000L

// ---- supervision thresholds (the timings that matter are config keys: stall_ms, hold_ms ...)
#define RIG_DRIFT_TICKS 3             // consecutive ticks out of tolerance before READY is left
#define RIG_OVERSPEED_TICKS 2         // consecutive ticks above max_mhz before OVERSPEED latches
#define RIG_DRIVEN_MARGIN_PPM 50000L  // duty this far above the feed-forward offset must turn the shaft
#define RIG_STALL_DUTY_PPM 300000L    // "high duty" for the STALL check (turns a free shaft at > 5 Hz)
#define RIG_MOVING_MHZ 1000L          // "near zero" for STALL; edges stopping above it: ENCODER
// The manual-valve window (PROTO_MANUAL_FIRE_MS) and tel_ms's floor (PROTO_CFG_TEL_MS_MIN_NONZERO)
// are the spec's: protocol_gen.h.
#define RIG_TX_RESERVE 128  // TEL is skipped unless this much TX room stays free after it

// ---- EEPROM layout (bytes): boot counter, then the config image (see config_store.h)
#define RIG_EE_BOOT_COUNT 0  // uint16 little-endian + its complement
#define RIG_EE_CONFIG 16     // "SR", config_version, key count, values, CRC-16
#define RIG_EE_MAGIC_0 'S'
#define RIG_EE_MAGIC_1 'R'

// ---- board
#if defined(__AVR_ATmega328P__) || !defined(__AVR__)  // Arduino Uno/Nano; native tests mimic it
#define RIG_PIN_IN1 7                                 // motor A direction (PD7)
#define RIG_PIN_IN2 6                                 // motor A direction (PD6)
#define RIG_PIN_IN3 5                                 // motor B direction (PD5)
#define RIG_PIN_IN4 4                                 // motor B direction (PD4)
#define RIG_PIN_ENA 9                                 // motor A PWM, OC1A (PB1)
#define RIG_PIN_ENB 10                                // motor B PWM, OC1B (PB2)
#define RIG_PIN_ENC_A 2                               // motor A encoder, INT0 (PD2)
#define RIG_PIN_ENC_B 3                               // motor B encoder, INT1 (PD3)
#define RIG_PWM_TOP 799       // Timer1 fast PWM mode 14, TOP = ICR1: 16 MHz / 800 = 20 kHz
#define RIG_UART_RX_SIZE 64   // power of two
#define RIG_UART_TX_SIZE 256  // power of two: a full reply plus telemetry never blocks
#define RIG_WDT_TIMEOUT WDTO_120MS
// The valve pins the firmware accepts (the free ones) are the spec's valve_pin `values`.
#else
#error "fw_defaults.h: no pin map for this board"
#endif

#endif
