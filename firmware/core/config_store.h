// The config keys in RAM, checked against the spec's ranges, and their EEPROM image with a
// version and a CRC-16 (defaults whenever the image is blank, corrupt or from another version).
#ifndef CONFIG_STORE_H
#define CONFIG_STORE_H

#include <stdint.h>

#include "protocol_gen.h"

// Position of each key in the spec's config table (and in ConfigStore), e.g. CFG_KP.
#define CFG_POSITION(id, name, min, max, def) CFG_##name,
enum CfgIndex : uint8_t { PROTO_CFG_LIST(CFG_POSITION) CFG_COUNT };
#undef CFG_POSITION

class ConfigStore {
 public:
  enum SaveResult : uint8_t { SAVE_BUSY, SAVE_DONE, SAVE_FAILED };

  // EEPROM image: 'S' 'R' config_version key_count, key_count × uint16 LE, CRC-16 LE over the rest.
  static const uint16_t IMAGE_BYTES = 4 + 2 * CFG_COUNT + 2;

  uint8_t load();  // from EEPROM; returns and keeps a PROTO_CFGSTAT_* code
  uint8_t status() const { return status_; }
  uint8_t reset_to_defaults();  // returns the number of keys

  int32_t get(CfgIndex key) const { return values_[key]; }
  // By wire id (any int32: no such key is PROTO_ERR_UNKNOWN_KEY): 0 when read or stored, else
  // PROTO_ERR_UNKNOWN_KEY or PROTO_ERR_OUT_OF_RANGE.
  uint8_t get_by_id(int32_t id, int32_t *value) const;
  uint8_t set_by_id(int32_t id, int32_t value);
  static uint8_t id_at(uint8_t index);

  // Non-blocking save: save_begin(), then save_step() from the main loop until it is not BUSY.
  void save_begin();
  bool saving() const { return saving_; }
  SaveResult save_step();

  // Boots since the EEPROM was first written: read, increment, write back (blocking, at boot).
  static uint16_t count_boot();

 private:
  uint8_t image_byte(uint16_t i) const;  // of the RAM values; CRC bytes from save_crc_
  uint16_t image_crc() const;
  static bool valid(uint8_t index, int32_t value);

  uint16_t values_[CFG_COUNT];
  uint16_t save_crc_;
  uint8_t save_pos_;
  uint8_t saving_;
  uint8_t status_;
};

#endif
