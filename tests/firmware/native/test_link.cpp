// Native tests of the core's serial side: boot, replies, NAKs, retransmits, E-stop, telemetry.
#include <stdlib.h>

#include "check.h"
#include "config_store.h"
#include "native_hal.h"
#include "sim_rig.h"

static bool is_nak(const Frame &f, const char *request, int code) {
  return f.name == "NAK" && f.request == request && f.fields.size() == 1 && f.fields[0] == code;
}

// Replaces the CRC of a frame with a wrong one.
static std::string with_bad_crc(std::string frame) {
  frame[frame.size() - 2] = frame[frame.size() - 2] == '0' ? '1' : '0';
  return frame;
}

TEST(boot_event_comes_first_then_idle) {
  SimRig rig;
  std::vector<Frame> frames = rig.take();
  CHECK(frames.size() >= 2);
  CHECK(frames[0].name == "BOOT" && frames[0].crc_ok);
  CHECK_EQ(frames[0].fields.size(), PROTO_REC_HELLO_NFIELDS);
  CHECK_EQ(frames[0].fields[PROTO_REC_HELLO_BOOT_COUNT], 1);
  CHECK_EQ(frames[0].fields[PROTO_REC_HELLO_RESET_CAUSE], PROTO_RESET_POWER_ON);
  CHECK(frames[1].name == "STATE");
  CHECK_EQ(frames[1].fields[0], PROTO_STATE_IDLE);
  CHECK_EQ(frames[1].fields[1], PROTO_STATE_BOOT);
  CHECK_EQ(frames[1].fields[2], PROTO_REASON_BOOT);
  CHECK(board.duty_ppm[0] == 0 && board.duty_ppm[1] == 0);
}

TEST(hello_reports_versions_boot_count_and_reset_cause) {
  SimRig rig;
  rig.boot(PROTO_RESET_EXTERNAL);
  Frame hello = rig.request("HELLO");
  CHECK(hello.name == "ACK" && hello.crc_ok);
  CHECK_EQ(hello.fields[PROTO_REC_HELLO_PROTO_MAJOR], PROTO_VERSION_MAJOR);
  CHECK_EQ(hello.fields[PROTO_REC_HELLO_SCHEMA_HASH], PROTO_SCHEMA_HASH);
  CHECK_EQ(hello.fields[PROTO_REC_HELLO_MOTORS], 2);
  CHECK_EQ(hello.fields[PROTO_REC_HELLO_CAPS], PROTO_CAP_ENCODERS);
  CHECK_EQ(hello.fields[PROTO_REC_HELLO_BOOT_COUNT], 2);
  CHECK_EQ(hello.fields[PROTO_REC_HELLO_RESET_CAUSE], PROTO_RESET_EXTERNAL);
}

TEST(bad_requests_get_the_right_nak_and_change_nothing) {
  SimRig rig;
  rig.take();
  rig.feed(rig.encode("LAUNCH", {}, 7));
  rig.feed(with_bad_crc(rig.encode("SPIN", {5000}, 8)));
  rig.feed(rig.encode("SPIN", {}, 9));
  rig.run_ms(2);
  std::vector<Frame> f = rig.take();
  CHECK_EQ(f.size(), 3);
  CHECK(is_nak(f[0], "?", PROTO_ERR_UNKNOWN_MESSAGE) && f[0].seq == 7);
  CHECK(is_nak(f[1], "?", PROTO_ERR_BAD_CRC) && f[1].seq == 8);
  CHECK(is_nak(f[2], "SPIN", PROTO_ERR_BAD_ARGUMENT) && f[2].seq == 9);
  CHECK(is_nak(rig.request("SPIN", {16001}), "SPIN", PROTO_ERR_OUT_OF_RANGE));
  CHECK(is_nak(rig.request("MOTOR", {2, 100}), "MOTOR", PROTO_ERR_OUT_OF_RANGE));
  CHECK(is_nak(rig.request("CFG_GET", {99}), "CFG_GET", PROTO_ERR_UNKNOWN_KEY));
  CHECK(is_nak(rig.request("CFG_GET", {256 + PROTO_CFG_KP}), "CFG_GET", PROTO_ERR_UNKNOWN_KEY));
  CHECK(is_nak(rig.request("CFG_SET", {256 + PROTO_CFG_ENC_PPR, 0}), "CFG_SET", PROTO_ERR_UNKNOWN_KEY));
  CHECK_EQ(rig.request("CFG_GET", {PROTO_CFG_ENC_PPR}).fields[1], PROTO_CFG_ENC_PPR_DEFAULT);
  CHECK(is_nak(rig.request("CFG_SET", {PROTO_CFG_KP, 5000}), "CFG_SET", PROTO_ERR_OUT_OF_RANGE));
  CHECK(is_nak(rig.request("CFG_LIST", {CFG_COUNT}), "CFG_LIST", PROTO_ERR_OUT_OF_RANGE));
  CHECK(is_nak(rig.request("TEL_RATE", {5}), "TEL_RATE", PROTO_ERR_OUT_OF_RANGE));
  CHECK_EQ(rig.status()[PROTO_REC_STATUS_STATE], PROTO_STATE_IDLE);
  CHECK(board.duty_ppm[0] == 0 && board.duty_ppm[1] == 0);
}

TEST(garbage_never_breaks_the_next_exchange) {
  SimRig rig;
  srand(4);
  std::string junk;
  for (int i = 0; i < 5000; i++) {
    char c = (char)(rand() & 0xFF);
    if (c != PROTO_ESTOP_BYTE) junk += c;
  }
  rig.feed(junk);
  rig.feed("\n");
  Frame pong = rig.request("PING");
  CHECK(pong.name == "ACK" && pong.request == "PING" && pong.crc_ok);
  Frame spin = rig.request("SPIN", {4000});
  CHECK(spin.name == "ACK" && spin.fields[1] == PROTO_STATE_SPINUP);
}

TEST(ack_goes_out_before_the_events_the_request_caused) {
  SimRig rig;
  rig.take();
  rig.feed(rig.encode("SPIN", {10000}));
  std::vector<Frame> f = rig.take();
  CHECK_EQ(f.size(), 2);
  CHECK(f[0].name == "ACK" && f[0].request == "SPIN");
  CHECK(f[1].name == "STATE" && f[1].fields[0] == PROTO_STATE_SPINUP &&
        f[1].fields[2] == PROTO_REASON_COMMAND);
}

TEST(retransmitted_request_gets_the_same_reply_without_running_again) {
  SimRig rig;
  CHECK(rig.request("SPIN", {10000}).name == "ACK");
  CHECK(rig.run_until_state(PROTO_STATE_READY, 3000));
  CHECK(rig.request("ARM").name == "ACK");
  rig.take();
  std::string fire = rig.encode("FIRE", {}, 42);
  rig.feed(fire);
  rig.run_ms(1);
  rig.feed(fire);  // the host missed the reply and sends the same frame again
  std::vector<Frame> f = rig.take();
  std::vector<Frame> replies;
  for (const Frame &x : f) {
    if (x.name == "ACK" || x.name == "NAK") replies.push_back(x);
  }
  CHECK_EQ(replies.size(), 2);
  CHECK(replies[0].name == "ACK" && replies[0].raw == replies[1].raw);
  CHECK_EQ(rig.events("SHOT").size(), 1);
  Frame again = rig.request("FIRE");  // a new seq: a new request, refused now
  CHECK(is_nak(again, "FIRE", PROTO_ERR_NOT_ARMED));
}

TEST(estop_byte_mid_frame_stops_the_motors_at_once) {
  SimRig rig;
  rig.request("SPIN", {10000});
  rig.run_ms(500);
  CHECK(board.duty_ppm[0] > 0);
  std::string spin = rig.encode("SPIN", {12000}, 77);
  rig.take();
  rig.feed(spin.substr(0, 5));
  rig.feed(std::string(1, (char)PROTO_ESTOP_BYTE));
  CHECK_EQ(board.duty_ppm[0], 0);  // within the byte handler, before any tick
  CHECK_EQ(board.duty_ppm[1], 0);
  rig.feed(spin.substr(5));  // the interrupted frame still arrives whole: refused
  std::vector<Frame> f = rig.take();
  CHECK_EQ(f.size(), 2);
  CHECK(f[0].name == "STATE" && f[0].fields[0] == PROTO_STATE_ESTOP && f[0].fields[2] == PROTO_REASON_ESTOP);
  CHECK(is_nak(f[1], "SPIN", PROTO_ERR_ESTOP_LATCHED) && f[1].seq == 77);
  rig.run_ms(100);
  CHECK_EQ(board.duty_ppm[0], 0);
  Frame clear = rig.request("CLEAR");
  CHECK(clear.name == "ACK" && clear.fields[0] == PROTO_STATE_ESTOP);
  CHECK_EQ(rig.status()[PROTO_REC_STATUS_STATE], PROTO_STATE_IDLE);
}

TEST(counters_count_frames_errors_and_naks) {
  SimRig rig;
  rig.keepalive = false;
  rig.request("PING");
  rig.feed(with_bad_crc(rig.encode("PING", {})));
  rig.feed("$1,PING\n");
  rig.feed("$" + std::string(200, '1') + "\n");
  rig.request("SPIN", {99999});
  Frame c = rig.request("COUNTERS");
  CHECK(c.name == "ACK");
  CHECK_EQ(c.fields[PROTO_REPLY_COUNTERS_FRAMES_OK], 3);
  CHECK_EQ(c.fields[PROTO_REPLY_COUNTERS_CRC_ERRORS], 1);
  CHECK_EQ(c.fields[PROTO_REPLY_COUNTERS_BAD_FRAMES], 1);
  CHECK_EQ(c.fields[PROTO_REPLY_COUNTERS_OVERRUNS], 1);
  CHECK_EQ(c.fields[PROTO_REPLY_COUNTERS_NAKS], 3);  // bad CRC, bad frame, SPIN out of range
  CHECK_EQ(c.fields[PROTO_REPLY_COUNTERS_LEASE_EXPIRIES], 0);
}

TEST(telemetry_comes_every_tel_ms_and_yields_to_replies) {
  SimRig rig;
  rig.clear_log();
  rig.run_ms(1000);
  size_t tel = rig.events("TEL").size();
  CHECK(tel >= 9 && tel <= 11);  // tel_ms = 100
  CHECK(rig.request("TEL_RATE", {250}).name == "ACK");
  rig.clear_log();
  rig.run_ms(1000);
  tel = rig.events("TEL").size();
  CHECK(tel >= 3 && tel <= 5);
  board.tx_room = 120;  // a nearly full transmit queue: telemetry waits, replies do not
  rig.clear_log();
  rig.run_ms(1000);
  CHECK_EQ(rig.events("TEL").size(), 0);
  CHECK(rig.request("PING").name == "ACK");
  CHECK(rig.request("TEL_RATE", {0}).name == "ACK");
  board.tx_room = 4096;
  rig.clear_log();
  rig.run_ms(500);
  CHECK_EQ(rig.events("TEL").size(), 0);
}

TEST(cfg_save_replies_once_the_eeprom_holds_the_image) {
  SimRig rig;
  CHECK(rig.request("STATUS").fields[PROTO_REC_STATUS_FLAGS] & PROTO_FLAG_CONFIG_DEFAULTS);
  CHECK(rig.request("CFG_SET", {PROTO_CFG_LEASE_MS, 1500}).name == "ACK");
  board.eeprom_busy_polls = 3;  // 3 ms per byte, like the real EEPROM
  uint64_t sent = rig.now_us;
  Frame saved = rig.request("CFG_SAVE");
  CHECK(saved.name == "ACK");
  CHECK_EQ(saved.fields[0], ConfigStore::IMAGE_BYTES);
  CHECK(rig.now_us - sent >= 3000ull * ConfigStore::IMAGE_BYTES);  // the loop ran meanwhile
  rig.boot(PROTO_RESET_EXTERNAL);
  CHECK_EQ(rig.request("CFG_GET", {PROTO_CFG_LEASE_MS}).fields[1], 1500);
  CHECK(!(rig.status()[PROTO_REC_STATUS_FLAGS] & PROTO_FLAG_CONFIG_DEFAULTS));
}

TEST(config_changes_only_while_the_motors_are_off) {
  SimRig rig;
  rig.request("SPIN", {4000});
  CHECK(is_nak(rig.request("CFG_SET", {PROTO_CFG_KP, 50}), "CFG_SET", PROTO_ERR_WRONG_STATE));
  CHECK(is_nak(rig.request("CFG_RESET"), "CFG_RESET", PROTO_ERR_WRONG_STATE));
  rig.request("STOP");
  rig.run_ms(500);  // STOP ramps the duty down first
  CHECK(rig.request("CFG_SET", {PROTO_CFG_KP, 50}).name == "ACK");
  Frame listed = rig.request("CFG_LIST", {CFG_KP});
  CHECK_EQ(listed.fields[PROTO_REPLY_CFG_LIST_COUNT], CFG_COUNT);
  CHECK_EQ(listed.fields[PROTO_REPLY_CFG_LIST_KEY], PROTO_CFG_KP);
  CHECK_EQ(listed.fields[PROTO_REPLY_CFG_LIST_VALUE], 50);
  Frame reset = rig.request("CFG_RESET");
  CHECK_EQ(reset.fields[0], CFG_COUNT);
  CHECK_EQ(rig.request("CFG_GET", {PROTO_CFG_KP}).fields[1], PROTO_CFG_KP_DEFAULT);
}

// Whether feeding `frame` ran CLEAR (a STATE event follows its ACK) or only resent its reply.
static bool clear_ran(SimRig &rig, const std::string &frame) {
  rig.take();
  rig.feed(frame);
  std::vector<Frame> f = rig.take();
  bool acked = !f.empty() && f[0].name == "ACK" && f[0].request == "CLEAR";
  return acked && f.size() == 2 && f[1].name == "STATE" && f[1].fields[2] == PROTO_REASON_CLEARED;
}

TEST(remembered_reply_is_forgotten_once_the_host_was_silent_for_a_lease) {
  SimRig rig;
  rig.keepalive = false;
  const std::string estop(1, (char)PROTO_ESTOP_BYTE), clear = rig.encode("CLEAR", {}, 9);
  rig.feed(estop);
  CHECK(clear_ran(rig, clear));
  rig.run_ms(PROTO_CFG_LEASE_MS_DEFAULT);  // exactly a lease of silence: the lease still holds
  rig.feed(estop);
  CHECK(!clear_ran(rig, clear));               // the same frame again: a retransmit, answered from memory
  rig.run_ms(PROTO_CFG_LEASE_MS_DEFAULT + 1);  // more than a lease of silence: that host is gone
  CHECK(clear_ran(rig, clear));
}
