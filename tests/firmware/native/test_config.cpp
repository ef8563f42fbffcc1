// Native tests of the config store: spec defaults and ranges, EEPROM image, CRC, boot counter.
#include <string.h>

#include "check.h"
#include "config_store.h"
#include "fw_defaults.h"
#include "native_hal.h"

// Runs a save the way the main loop does; returns the result and counts the loop passes.
static ConfigStore::SaveResult save(ConfigStore &cfg, int *passes) {
  cfg.save_begin();
  ConfigStore::SaveResult r;
  *passes = 0;
  while ((r = cfg.save_step()) == ConfigStore::SAVE_BUSY) ++*passes;
  return r;
}

// A blank EEPROM, then a saved image whose kp is not the default.
static void save_image_with_kp(int32_t kp) {
  board.reset();
  ConfigStore cfg;
  cfg.load();
  cfg.set_by_id(PROTO_CFG_KP, kp);
  int passes;
  save(cfg, &passes);
}

TEST(config_defaults_are_the_specs) {
  board.reset();
  ConfigStore cfg;
  CHECK_EQ(cfg.load(), PROTO_CFGSTAT_BLANK);
  CHECK_EQ(cfg.get(CFG_ENC_PPR), PROTO_CFG_ENC_PPR_DEFAULT);
  CHECK_EQ(cfg.get(CFG_INVERT_B), PROTO_CFG_INVERT_B_DEFAULT);
  CHECK_EQ(cfg.get(CFG_KP), PROTO_CFG_KP_DEFAULT);
  CHECK_EQ(cfg.get(CFG_LEASE_MS), PROTO_CFG_LEASE_MS_DEFAULT);
  CHECK_EQ(cfg.get(CFG_SPINUP_TIMEOUT_MS), PROTO_CFG_SPINUP_TIMEOUT_MS_DEFAULT);
  int32_t v;
  CHECK_EQ(cfg.get_by_id(PROTO_CFG_STALL_MS, &v), 0);
  CHECK_EQ(v, PROTO_CFG_STALL_MS_DEFAULT);
  CHECK_EQ(ConfigStore::id_at(CFG_COUNT - 1), PROTO_CFG_SP_WEIGHT_PM);
}

TEST(config_set_checks_key_and_range) {
  board.reset();
  ConfigStore cfg;
  cfg.load();
  int32_t v;
  CHECK_EQ(cfg.set_by_id(200, 1), PROTO_ERR_UNKNOWN_KEY);
  CHECK_EQ(cfg.get_by_id(0, &v), PROTO_ERR_UNKNOWN_KEY);
  CHECK_EQ(cfg.set_by_id(256 + PROTO_CFG_ENC_PPR, 0), PROTO_ERR_UNKNOWN_KEY);  // not enc_ppr's low byte
  CHECK_EQ(cfg.get_by_id(-256 + PROTO_CFG_KP, &v), PROTO_ERR_UNKNOWN_KEY);
  CHECK_EQ(cfg.get(CFG_ENC_PPR), PROTO_CFG_ENC_PPR_DEFAULT);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_LEASE_MS, PROTO_CFG_LEASE_MS_MIN - 1), PROTO_ERR_OUT_OF_RANGE);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_LEASE_MS, PROTO_CFG_LEASE_MS_MAX + 1), PROTO_ERR_OUT_OF_RANGE);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_LEASE_MS, 250), 0);
  CHECK_EQ(cfg.get(CFG_LEASE_MS), 250);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_VALVE_PIN, 13), PROTO_ERR_OUT_OF_RANGE);  // the bootloader's LED
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_VALVE_PIN, 9), PROTO_ERR_OUT_OF_RANGE);   // motor A PWM
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_VALVE_PIN, 2), PROTO_ERR_OUT_OF_RANGE);   // encoder A
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_VALVE_PIN, 12), 0);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_VALVE_PIN, 17), 0);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_TEL_MS, 5), PROTO_ERR_OUT_OF_RANGE);  // 0 = off, else >= 20
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_TEL_MS, 0), 0);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_TEL_MS, 20), 0);
}

TEST(config_save_survives_a_reload) {
  board.reset();
  ConfigStore cfg;
  cfg.load();
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_KP, 123), 0);
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_VALVE_PIN, 8), 0);
  int passes;
  CHECK_EQ(save(cfg, &passes), ConfigStore::SAVE_DONE);
  CHECK(passes > ConfigStore::IMAGE_BYTES);  // one byte per pass, waiting while the EEPROM is busy
  ConfigStore again;
  CHECK_EQ(again.load(), PROTO_CFGSTAT_OK);
  CHECK_EQ(again.get(CFG_KP), 123);
  CHECK_EQ(again.get(CFG_VALVE_PIN), 8);
  CHECK_EQ(again.get(CFG_LEASE_MS), PROTO_CFG_LEASE_MS_DEFAULT);
}

TEST(config_save_writes_only_changed_bytes) {
  board.reset();
  ConfigStore cfg;
  cfg.load();
  int passes;
  CHECK_EQ(save(cfg, &passes), ConfigStore::SAVE_DONE);
  CHECK_EQ(board.eeprom_writes, ConfigStore::IMAGE_BYTES);  // blank: every byte differs
  board.eeprom_writes = 0;
  CHECK_EQ(save(cfg, &passes), ConfigStore::SAVE_DONE);
  CHECK_EQ(board.eeprom_writes, 0);                    // the same image again: no wear at all
  CHECK_EQ(cfg.set_by_id(PROTO_CFG_ARM_MS, 7000), 0);  // 5000 -> 7000: 0x1388 -> 0x1B58
  CHECK_EQ(save(cfg, &passes), ConfigStore::SAVE_DONE);
  CHECK(board.eeprom_writes >= 2 && board.eeprom_writes <= 4);  // both bytes of the value, and the CRC's
  ConfigStore again;
  CHECK_EQ(again.load(), PROTO_CFGSTAT_OK);
  CHECK_EQ(again.get(CFG_ARM_MS), 7000);
}

TEST(config_with_a_bad_crc_falls_back_to_defaults) {
  save_image_with_kp(321);
  board.eeprom[RIG_EE_CONFIG + 4 + 2 * CFG_KP] ^= 0x01;  // flip one bit of kp
  ConfigStore again;
  CHECK_EQ(again.load(), PROTO_CFGSTAT_BAD_CRC);
  CHECK_EQ(again.get(CFG_KP), PROTO_CFG_KP_DEFAULT);
}

TEST(config_from_another_version_falls_back_to_defaults) {
  save_image_with_kp(321);
  board.eeprom[RIG_EE_CONFIG + 2] = PROTO_CONFIG_VERSION + 1;
  ConfigStore again;
  CHECK_EQ(again.load(), PROTO_CFGSTAT_OTHER_VERSION);
  CHECK_EQ(again.get(CFG_KP), PROTO_CFG_KP_DEFAULT);
}

TEST(config_save_reports_a_write_that_does_not_stick) {
  board.reset();
  ConfigStore cfg;
  cfg.load();
  cfg.save_begin();
  ConfigStore::SaveResult r;
  int steps = 0;
  while ((r = cfg.save_step()) == ConfigStore::SAVE_BUSY) {
    if (++steps == 20) board.eeprom[RIG_EE_CONFIG] = 0x00;  // a worn cell loses the written magic byte
  }
  CHECK_EQ(r, ConfigStore::SAVE_FAILED);
  CHECK(!cfg.saving());
}

TEST(boot_counter_counts_from_blank_and_survives) {
  board.reset();
  CHECK_EQ(ConfigStore::count_boot(), 1);
  CHECK_EQ(ConfigStore::count_boot(), 2);
  CHECK_EQ(ConfigStore::count_boot(), 3);
  board.eeprom[RIG_EE_BOOT_COUNT + 2] ^= 0xFF;  // a torn write: the check no longer matches
  CHECK_EQ(ConfigStore::count_boot(), 1);
}
