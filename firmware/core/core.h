// Entry points of the portable firmware core, called by the board layer (or the native tests).
#ifndef CORE_H
#define CORE_H

#include <stdint.h>

#include "config_store.h"
#include "rig.h"
#include "speed_estimator.h"

struct CoreBoot {
  uint16_t boot_count;
  uint8_t reset_cause;  // PROTO_RESET_* bits (the AVR's MCUSR bits, same layout)
};

extern ConfigStore config;
extern Rig rig;
extern CoreBoot core_boot;

// Loads the config, counts the boot, sends the BOOT event, enters IDLE. Motors stay off.
void core_init(uint8_t reset_cause, uint32_t now_ms);
// One received byte, read at now_ms / now_us (the µs clock times the host lease from the
// frame's last byte): framing, E-stop, commands, replies.
void core_rx_byte(uint8_t byte, uint32_t now_ms, uint32_t now_us);
// One control tick (RIG_TICK_HZ), with the encoder inputs captured at now_us.
void core_tick(uint32_t now_ms, uint32_t now_us, const EncoderSnapshot snaps[RIG_MOTORS]);
// Every main-loop pass: lease, valve pulse, EEPROM writes, telemetry.
void core_poll(uint32_t now_ms, uint32_t now_us);

#endif
