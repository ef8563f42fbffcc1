// What each request does: arguments checked against the spec's tables, the rig or the config
// told, reply fields filled. One handler per request, one table.
#include "commands.h"

#include "core.h"
#include "fw_defaults.h"
#include "hal.h"
#include "link.h"

namespace {

typedef uint8_t (*Handler)(const int32_t *args, uint32_t now_ms, int32_t *reply);

const int32_t WIRE_MAX = 0x7FFFFFFFL;  // counters and clocks go on the wire modulo 2^31

// Config changes take effect at once: the rig re-reads its keys (the motors are off).
void config_changed() {
  rig.configure();
  link_set_tel_period((uint16_t)config.get(CFG_TEL_MS));
}

// Config may change only while nothing moves (motors off, valve shut) and no save is writing
// the EEPROM image.
uint8_t config_locked() {
  return (!rig.at_rest() || config.saving()) ? PROTO_ERR_WRONG_STATE : 0;
}

uint8_t hello(const int32_t *, uint32_t, int32_t *reply) {
  command_hello(reply);
  return 0;
}

uint8_t ping(const int32_t *args, uint32_t now_ms, int32_t *reply) {
  reply[PROTO_REPLY_PING_UPTIME_MS] = (int32_t)(now_ms & WIRE_MAX);
  reply[PROTO_REPLY_PING_RENEWED] = rig.renew_lease((uint16_t)args[PROTO_ARG_PING_LEASE]);
  return 0;
}

// The host that commands motion owns the lease from then on. Not inlined: SPIN and MOTOR share
// it (each copy costs ~80 bytes of AVR flash).
__attribute__((noinline)) uint8_t motion_taken(uint8_t code, int32_t token) {
  if (!code) rig.take_lease((uint16_t)token);
  return code;
}

uint8_t spin(const int32_t *args, uint32_t now_ms, int32_t *reply) {
  uint8_t code = rig.spin(args[PROTO_ARG_SPIN_SPIN_MHZ], now_ms);
  reply[PROTO_REPLY_SPIN_SPIN_MHZ] = args[PROTO_ARG_SPIN_SPIN_MHZ];
  reply[PROTO_REPLY_SPIN_STATE] = rig.state();
  return motion_taken(code, args[PROTO_ARG_SPIN_LEASE]);
}

uint8_t motor(const int32_t *args, uint32_t now_ms, int32_t *reply) {
  reply[PROTO_REPLY_MOTOR_MOTOR] = args[PROTO_ARG_MOTOR_MOTOR];
  reply[PROTO_REPLY_MOTOR_DUTY_PM] = args[PROTO_ARG_MOTOR_DUTY_PM];
  uint8_t code = rig.manual((uint8_t)args[PROTO_ARG_MOTOR_MOTOR], args[PROTO_ARG_MOTOR_DUTY_PM], now_ms);
  return motion_taken(code, args[PROTO_ARG_MOTOR_LEASE]);
}

uint8_t stop(const int32_t *, uint32_t now_ms, int32_t *reply) {
  rig.stop(now_ms);
  reply[PROTO_REPLY_STOP_STATE] = rig.state();
  return 0;
}

uint8_t clear(const int32_t *, uint32_t now_ms, int32_t *reply) {
  rig.clear(now_ms, &reply[PROTO_REPLY_CLEAR_WAS], &reply[PROTO_REPLY_CLEAR_FAULTS]);
  return 0;
}

uint8_t status(const int32_t *, uint32_t, int32_t *reply) {
  rig.status(reply);
  return 0;
}

uint8_t arm(const int32_t *, uint32_t now_ms, int32_t *reply) {
  reply[PROTO_REPLY_ARM_WINDOW_MS] = config.get(CFG_ARM_MS);
  return rig.arm(now_ms);
}

uint8_t fire(const int32_t *, uint32_t now_ms, int32_t *reply) {
  return rig.fire(now_ms, &reply[PROTO_REPLY_FIRE_SHOT], &reply[PROTO_REPLY_FIRE_VALVE_MS]);
}

uint8_t cfg_get(const int32_t *args, uint32_t, int32_t *reply) {
  reply[PROTO_REPLY_CFG_GET_KEY] = args[PROTO_ARG_CFG_GET_KEY];
  return config.get_by_id(args[PROTO_ARG_CFG_GET_KEY], &reply[PROTO_REPLY_CFG_GET_VALUE]);
}

uint8_t cfg_set(const int32_t *args, uint32_t, int32_t *reply) {
  int32_t key = args[PROTO_ARG_CFG_SET_KEY], value = args[PROTO_ARG_CFG_SET_VALUE];
  int32_t ignored;
  if (uint8_t code = config.get_by_id(key, &ignored)) return code;  // UNKNOWN_KEY before WRONG_STATE
  if (uint8_t code = config_locked()) return code;
  if (uint8_t code = config.set_by_id(key, value)) return code;
  config_changed();
  reply[PROTO_REPLY_CFG_SET_KEY] = key;
  reply[PROTO_REPLY_CFG_SET_VALUE] = value;
  return 0;
}

uint8_t cfg_list(const int32_t *args, uint32_t, int32_t *reply) {
  int32_t index = args[PROTO_ARG_CFG_LIST_INDEX];
  if (index >= CFG_COUNT) return PROTO_ERR_OUT_OF_RANGE;
  reply[PROTO_REPLY_CFG_LIST_INDEX] = index;
  reply[PROTO_REPLY_CFG_LIST_COUNT] = CFG_COUNT;
  reply[PROTO_REPLY_CFG_LIST_KEY] = ConfigStore::id_at((uint8_t)index);
  reply[PROTO_REPLY_CFG_LIST_VALUE] = config.get((CfgIndex)index);
  return 0;
}

uint8_t cfg_save(const int32_t *, uint32_t, int32_t *) {
  if (config.saving()) return PROTO_ERR_WRONG_STATE;
  config.save_begin();
  return COMMAND_DEFERRED;
}

uint8_t cfg_reset(const int32_t *, uint32_t, int32_t *reply) {
  if (uint8_t code = config_locked()) return code;
  reply[PROTO_REPLY_CFG_RESET_COUNT] = config.reset_to_defaults();
  config_changed();
  return 0;
}

uint8_t tel_rate(const int32_t *args, uint32_t, int32_t *reply) {
  int32_t period = args[PROTO_ARG_TEL_RATE_PERIOD_MS];
  if (config.saving()) return PROTO_ERR_WRONG_STATE;
  if (uint8_t code = config.set_by_id(PROTO_CFG_TEL_MS, period))
    return code;  // below tel_ms's min_nonzero too
  link_set_tel_period((uint16_t)period);
  reply[PROTO_REPLY_TEL_RATE_PERIOD_MS] = period;
  return 0;
}

uint8_t counters(const int32_t *, uint32_t, int32_t *reply) {
  const frame_rx_t *rx = link_rx_counters();
  reply[PROTO_REPLY_COUNTERS_FRAMES_OK] = (int32_t)(rx->frames_ok & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_CRC_ERRORS] = (int32_t)(rx->crc_errors & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_BAD_FRAMES] = (int32_t)(rx->bad_frames & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_OVERRUNS] = (int32_t)(rx->overruns & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_RX_DROPPED] = (int32_t)(hal_rx_dropped() & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_NAKS] = (int32_t)(link_naks() & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_LOOP_OVERRUNS] = (int32_t)(hal_loop_overruns() & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_LEASE_EXPIRIES] = (int32_t)(rig.lease_expiries() & WIRE_MAX);
  reply[PROTO_REPLY_COUNTERS_LEASE_RENEWALS] = (int32_t)(rig.lease_renewals() & WIRE_MAX);
  return 0;
}

// Indexed by PROTO_REQ_*, in flash: one row per request of the spec, in the spec's order, each
// the handler named after its request (PROTO_REQUEST_LIST), so a request without its handler
// does not compile and no handler can sit in another request's slot.
#define HANDLER_ROW(index, NAME, name) name,
const Handler HANDLERS[] PROTO_PGM = {PROTO_REQUEST_LIST(HANDLER_ROW)};
#undef HANDLER_ROW
#define SLOT_CHECK(index, NAME, name) \
  static_assert(PROTO_REQ_##NAME == (index), "PROTO_REQUEST_LIST is out of step with PROTO_REQ_" #NAME);
PROTO_REQUEST_LIST(SLOT_CHECK)
#undef SLOT_CHECK
static_assert(sizeof HANDLERS / sizeof HANDLERS[0] == PROTO_REQ_COUNT, "one handler per request");

// Arguments whose range the generic table check must not judge: config keys answer
// UNKNOWN_KEY, config values are checked against their key's own range.
bool range_checked_by_handler(uint8_t msg) {
  return msg == PROTO_REQ_CFG_GET || msg == PROTO_REQ_CFG_SET;
}

}  // namespace

uint8_t command_run(const frame_request_t *req, uint32_t now_ms, int32_t *reply) {
  if (!range_checked_by_handler(req->msg) && frame_first_bad_arg(req) >= 0) return PROTO_ERR_OUT_OF_RANGE;
  Handler handler;
  PROTO_PGM_COPY(&handler, &HANDLERS[req->msg], sizeof handler);
  return handler(req->args, now_ms, reply);
}

uint8_t command_poll(int32_t *reply) {
  switch (config.save_step()) {
    case ConfigStore::SAVE_BUSY:
      return COMMAND_DEFERRED;
    case ConfigStore::SAVE_FAILED:
      return PROTO_ERR_EEPROM;
    case ConfigStore::SAVE_DONE:
      break;
  }
  reply[PROTO_REPLY_CFG_SAVE_BYTES] = ConfigStore::IMAGE_BYTES;
  return 0;
}

void command_hello(int32_t *fields) {
  fields[PROTO_REC_HELLO_PROTO_MAJOR] = PROTO_VERSION_MAJOR;
  fields[PROTO_REC_HELLO_PROTO_MINOR] = PROTO_VERSION_MINOR;
  fields[PROTO_REC_HELLO_SCHEMA_HASH] = PROTO_SCHEMA_HASH;
  fields[PROTO_REC_HELLO_FW_MAJOR] = FW_VERSION_MAJOR;
  fields[PROTO_REC_HELLO_FW_MINOR] = FW_VERSION_MINOR;
  fields[PROTO_REC_HELLO_FW_PATCH] = FW_VERSION_PATCH;
  fields[PROTO_REC_HELLO_CAPS] = rig.caps();
  fields[PROTO_REC_HELLO_MOTORS] = RIG_MOTORS;
  fields[PROTO_REC_HELLO_BOOT_COUNT] = core_boot.boot_count;
  fields[PROTO_REC_HELLO_RESET_CAUSE] = core_boot.reset_cause;
  fields[PROTO_REC_HELLO_CONFIG_STATUS] = config.status();
}
