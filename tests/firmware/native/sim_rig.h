// A simulated rig around the real core: DC-motor plants with encoders, a clock, and a host that
// speaks frames. Time only moves in run_ms()/step_us(), in 100 µs plant steps, 4 ms control ticks,
// 1 ms polls.
#ifndef SIM_RIG_H
#define SIM_RIG_H

#include <stdint.h>

#include <string>
#include <vector>

#include "speed_estimator.h"

// First-order DC motor + L298N (the emulator's model): ω_ss = no_load·(|u| − d0)/(1 − d0)·sign(u).
struct Plant {
  double no_load_hz = 25.0, tau_s = 0.25, deadband = 0.06, coast_tau_s = 1.0, supply = 1.0;
  bool locked = false, encoder_unplugged = false;
  double speed_hz = 0;  // own frame
  double phase = 0;     // fraction of the way to the next encoder edge
  EncoderSnapshot encoder = {0, 0};
  void step(double duty, double dt_s, uint64_t t_us, int ppr);
};

struct Frame {
  int seq = -1;
  std::string name;     // event name, or ACK / NAK
  std::string request;  // for ACK / NAK
  std::vector<int32_t> fields;
  std::string raw;
  bool crc_ok = false;
};

class SimRig {
 public:
  SimRig();                        // blank EEPROM, power-on boot
  void boot(uint8_t reset_cause);  // reset the chip (EEPROM kept)
  void run_ms(uint32_t ms);
  void step_us(uint32_t us);            // in whole 100 µs plant steps
  void feed(const std::string &bytes);  // into core_rx_byte, at the current time
  // SPIN, MOTOR and PING given all but their last argument get lease_token as it.
  std::string encode(const char *name, const std::vector<int32_t> &args, int seq = -1);
  // Sends a request and runs until its reply arrives (at most 2 s); the reply, or name "" if none.
  Frame request(const char *name, const std::vector<int32_t> &args = {});
  // Frames sent since the last call; events are also kept in the event log.
  std::vector<Frame> take();
  std::vector<Frame> events(const char *name);  // from the log, oldest first
  Frame last_event(const char *name);
  void clear_log() { log_.clear(); }
  std::vector<int32_t> status();  // STATUS reply fields
  // Runs until a STATE event (sent from now on) enters state: true, or false when time is up.
  bool run_until_state(int state, uint32_t max_ms);

  Plant plant[2];
  int ppr = 20;
  bool keepalive = true;  // PING every 300 ms inside run_ms, like the host client
  uint64_t now_us = 0;
  uint8_t next_seq = 0;
  int32_t lease_token = 4242;  // this host's (PROTOCOL.md, "The host lease")

 private:
  std::vector<Frame> log_;
  size_t parsed_ = 0;
  uint64_t next_tick_us_ = 0, next_poll_us_ = 0, next_ping_us_ = 0;
};

Frame parse_frame(const std::string &line);

#endif
