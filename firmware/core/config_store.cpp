// The config keys in RAM, checked against the spec's ranges, and their EEPROM image with a
// version and a CRC-16 (defaults whenever the image is blank, corrupt or from another version).
#include "config_store.h"

#include "frame.h"
#include "fw_defaults.h"
#include "hal.h"

namespace {

// The spec's config table (protocol_gen.h's PROTO_CFG_LIST) in 16-bit flash rows: every range
// fits the 16-bit store, and a spec change that breaks this fails to compile here.
struct Row {
  uint8_t id;
  uint16_t min, max, def;
};

#define CFG_FITS(id, name, min, max, def) \
  static_assert((min) >= 0 && (max) <= 65535L, "config key " #name " needs a wider ConfigStore");
PROTO_CFG_LIST(CFG_FITS)
#undef CFG_FITS

#define CFG_ROW(id, name, min, max, def) {id, (uint16_t)(min), (uint16_t)(max), (uint16_t)(def)},
const Row ROWS[CFG_COUNT] PROTO_PGM = {PROTO_CFG_LIST(CFG_ROW)};
#undef CFG_ROW

Row row(uint8_t index) {
  Row r;
  PROTO_PGM_COPY(&r, &ROWS[index], sizeof r);
  return r;
}

// The id as it came off the wire, all 32 bits: a narrowing cast would make id 257 key 1.
int16_t index_of(int32_t id) {
  for (uint8_t i = 0; i < CFG_COUNT; i++) {
    if (row(i).id == id) return i;
  }
  return -1;
}

}  // namespace

static_assert(CFG_COUNT == PROTO_CFG_COUNT, "config table and CfgIndex disagree");
static_assert(ConfigStore::IMAGE_BYTES <= 255, "save_pos_ is 8 bits");

uint8_t ConfigStore::id_at(uint8_t index) {
  return row(index).id;
}

bool ConfigStore::valid(uint8_t index, int32_t value) {
  Row r = row(index);
  if (value < r.min || value > r.max) return false;
#define CFG_ONE_OF(id, name, mask) \
  if (index == CFG_##name) return ((mask) >> value) & 1;
  PROTO_CFG_VALUES_LIST(CFG_ONE_OF)  // the spec's `values`: within min..max, only these
#undef CFG_ONE_OF
#define CFG_OFF_OR_FROM(id, name, min_nonzero) \
  if (index == CFG_##name) return value == 0 || value >= (min_nonzero);
  PROTO_CFG_MIN_NONZERO_LIST(CFG_OFF_OR_FROM)  // the spec's `min_nonzero`: 0 (off) or from there on
#undef CFG_OFF_OR_FROM
  return true;
}

uint8_t ConfigStore::reset_to_defaults() {
  for (uint8_t i = 0; i < CFG_COUNT; i++) values_[i] = row(i).def;
  return CFG_COUNT;
}

uint8_t ConfigStore::get_by_id(int32_t id, int32_t *value) const {
  int16_t index = index_of(id);
  if (index < 0) return PROTO_ERR_UNKNOWN_KEY;
  *value = values_[index];
  return 0;
}

uint8_t ConfigStore::set_by_id(int32_t id, int32_t value) {
  int16_t index = index_of(id);
  if (index < 0) return PROTO_ERR_UNKNOWN_KEY;
  if (!valid((uint8_t)index, value)) return PROTO_ERR_OUT_OF_RANGE;
  values_[index] = (uint16_t)value;
  return 0;
}

uint8_t ConfigStore::image_byte(uint16_t i) const {
  switch (i) {
    case 0:
      return RIG_EE_MAGIC_0;
    case 1:
      return RIG_EE_MAGIC_1;
    case 2:
      return PROTO_CONFIG_VERSION;
    case 3:
      return CFG_COUNT;
  }
  if (i < IMAGE_BYTES - 2) {
    uint16_t v = values_[(i - 4) / 2];
    return (uint8_t)((i & 1) ? v >> 8 : v);
  }
  return (uint8_t)(i == IMAGE_BYTES - 2 ? save_crc_ : save_crc_ >> 8);
}

uint16_t ConfigStore::image_crc() const {
  char image[IMAGE_BYTES - 2];
  for (uint8_t i = 0; i < sizeof image; i++) image[i] = (char)image_byte(i);
  return frame_crc16(image, sizeof image);
}

uint8_t ConfigStore::load() {
  saving_ = 0;
  reset_to_defaults();
  uint8_t image[IMAGE_BYTES];
  bool blank = true;
  for (uint8_t i = 0; i < IMAGE_BYTES; i++) {
    image[i] = hal_eeprom_read(RIG_EE_CONFIG + i);
    blank = blank && image[i] == 0xFF;
  }
  if (blank) return status_ = PROTO_CFGSTAT_BLANK;
  if (image[0] != RIG_EE_MAGIC_0 || image[1] != RIG_EE_MAGIC_1) return status_ = PROTO_CFGSTAT_BAD_CRC;
  if (image[2] != PROTO_CONFIG_VERSION || image[3] != CFG_COUNT) return status_ = PROTO_CFGSTAT_OTHER_VERSION;
  uint16_t stored = (uint16_t)(image[IMAGE_BYTES - 2] | image[IMAGE_BYTES - 1] << 8);
  if (frame_crc16((const char *)image, IMAGE_BYTES - 2) != stored) return status_ = PROTO_CFGSTAT_BAD_CRC;
  for (uint8_t i = 0; i < CFG_COUNT; i++) {
    uint16_t v = (uint16_t)(image[4 + 2 * i] | image[5 + 2 * i] << 8);
    if (valid(i, v)) values_[i] = v;  // an in-range check the CRC cannot give; default otherwise
  }
  return status_ = PROTO_CFGSTAT_OK;
}

void ConfigStore::save_begin() {
  save_crc_ = image_crc();
  save_pos_ = 0;
  saving_ = 1;
}

ConfigStore::SaveResult ConfigStore::save_step() {
  if (!saving_) return SAVE_DONE;
  if (hal_eeprom_busy()) return SAVE_BUSY;
  if (save_pos_ < IMAGE_BYTES) {
    uint16_t addr = RIG_EE_CONFIG + save_pos_;
    uint8_t b = image_byte(save_pos_++);
    if (hal_eeprom_read(addr) != b) hal_eeprom_write(addr, b);  // unchanged bytes cost no wear
    return SAVE_BUSY;
  }
  saving_ = 0;
  for (uint8_t i = 0; i < IMAGE_BYTES; i++) {
    if (hal_eeprom_read(RIG_EE_CONFIG + i) != image_byte(i)) return SAVE_FAILED;
  }
  return SAVE_DONE;
}

uint16_t ConfigStore::count_boot() {
  uint8_t raw[4];
  for (uint8_t i = 0; i < 4; i++) raw[i] = hal_eeprom_read(RIG_EE_BOOT_COUNT + i);
  uint16_t count = (uint16_t)(raw[0] | raw[1] << 8);
  uint16_t check = (uint16_t)(raw[2] | raw[3] << 8);
  if ((uint16_t)~count != check) count = 0;  // blank (0xFFFF/0xFFFF) or torn: start again
  if (count < 0xFFFF) count++;
  uint16_t inverse = (uint16_t)~count;
  const uint8_t out[4] = {(uint8_t)count, (uint8_t)(count >> 8), (uint8_t)inverse, (uint8_t)(inverse >> 8)};
  for (uint8_t i = 0; i < 4; i++) {
    while (hal_eeprom_busy()) {
    }
    if (raw[i] != out[i]) hal_eeprom_write(RIG_EE_BOOT_COUNT + i, out[i]);
  }
  return count;
}
