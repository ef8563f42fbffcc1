// Entry points of the portable firmware core, called by the board layer (or the native tests).
#include "core.h"

#include "hal.h"
#include "link.h"

ConfigStore config;
Rig rig;
CoreBoot core_boot;

void core_init(uint8_t reset_cause, uint32_t now_ms) {
  hal_motor_write(RIG_MOTOR_A, 0);
  hal_motor_write(RIG_MOTOR_B, 0);
  config.load();
  core_boot.boot_count = ConfigStore::count_boot();
  core_boot.reset_cause = reset_cause & PROTO_RESET_ALL;
  rig.init();
  link_init((uint16_t)config.get(CFG_TEL_MS), now_ms);
  link_send_boot();
  rig.start(now_ms);
}

void core_rx_byte(uint8_t byte, uint32_t now_ms, uint32_t now_us) {
  link_rx_byte(byte, now_ms, now_us);
}

void core_tick(uint32_t now_ms, uint32_t now_us, const EncoderSnapshot snaps[RIG_MOTORS]) {
  rig.tick(now_ms, now_us, snaps);
}

void core_poll(uint32_t now_ms, uint32_t now_us) {
  rig.poll(now_ms, now_us);
  link_poll(now_ms);
}
