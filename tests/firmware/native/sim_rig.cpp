// A simulated rig around the real core: DC-motor plants with encoders, a clock, and a host that
// speaks frames. Time only moves in run_ms()/step_us(), in 100 µs plant steps, 4 ms control ticks,
// 1 ms polls.
#include "sim_rig.h"

#include <math.h>
#include <stdlib.h>

#include "core.h"
#include "frame.h"
#include "native_hal.h"

static const uint32_t PLANT_STEP_US = 100;
static const uint32_t TICK_US = 1000000 / RIG_TICK_HZ;

void Plant::step(double duty, double dt_s, uint64_t t_us, int ppr) {
  if (locked) {
    speed_hz = 0;
    return;
  }
  double u = duty * supply;
  double target = 0, tau = coast_tau_s;
  if (duty != 0) {
    tau = tau_s;
    double mag = fabs(u);
    if (mag > deadband) target = (u > 0 ? 1 : -1) * no_load_hz * (mag - deadband) / (1 - deadband);
  }
  double before = speed_hz;
  speed_hz += (target - speed_hz) * dt_s / tau;
  if (ppr <= 0) return;
  double advance = fabs(0.5 * (before + speed_hz)) * ppr * dt_s;
  if (advance <= 0) return;
  while (phase + advance >= 1.0) {
    double frac = (1.0 - phase) / advance;  // where in this step the edge fell
    advance -= 1.0 - phase;
    phase = 0;
    uint64_t edge_us = t_us + (uint64_t)(frac * dt_s * 1e6);
    if (!encoder_unplugged) {
      encoder.edges++;
      encoder.last_edge_us = (uint32_t)(edge_us & ~3ull);  // micros() counts in 4 µs steps
    }
  }
  phase += advance;
}

SimRig::SimRig() {
  board.reset();
  boot(PROTO_RESET_POWER_ON);
}

void SimRig::boot(uint8_t reset_cause) {
  board.tx.clear();
  board.duty_log[0].clear();
  board.duty_log[1].clear();
  parsed_ = 0;
  log_.clear();
  for (Plant &p : plant) p.encoder = {0, (uint32_t)now_us};
  core_init(reset_cause, (uint32_t)(now_us / 1000));
  next_tick_us_ = now_us + TICK_US;
  next_poll_us_ = now_us + 1000;
  next_ping_us_ = now_us + 300000;
}

void SimRig::step_us(uint32_t us) {
  uint64_t end = now_us + us;
  while (now_us < end) {
    for (int m = 0; m < 2; m++) plant[m].step(board.duty_ppm[m] / 1e6, PLANT_STEP_US / 1e6, now_us, ppr);
    now_us += PLANT_STEP_US;
    uint32_t ms = (uint32_t)(now_us / 1000);
    if (now_us >= next_poll_us_) {
      next_poll_us_ += 1000;
      core_poll(ms, (uint32_t)now_us);
    }
    if (now_us >= next_tick_us_) {
      next_tick_us_ += TICK_US;
      EncoderSnapshot snaps[2] = {plant[0].encoder, plant[1].encoder};
      core_tick(ms, (uint32_t)now_us, snaps);
    }
    if (keepalive && now_us >= next_ping_us_) {
      next_ping_us_ += 300000;
      feed(encode("PING", {}));
    }
  }
}

void SimRig::run_ms(uint32_t ms) {
  step_us(ms * 1000);
}

void SimRig::feed(const std::string &bytes) {
  for (unsigned char c : bytes) core_rx_byte(c, (uint32_t)(now_us / 1000), (uint32_t)now_us);
}

std::string SimRig::encode(const char *name, const std::vector<int32_t> &args, int seq) {
  if (seq < 0) seq = next_seq++;
  std::vector<int32_t> full = args;
  std::string request = name;
  int lease_arg = request == "PING"    ? PROTO_ARG_PING_LEASE
                  : request == "SPIN"  ? PROTO_ARG_SPIN_LEASE
                  : request == "MOTOR" ? PROTO_ARG_MOTOR_LEASE
                                       : -1;
  if (lease_arg >= 0 && args.size() == (size_t)lease_arg) full.push_back(lease_token);
  char line[PROTO_MAX_FRAME_BYTES + 1];
  size_t n = frame_format(line, sizeof line, (uint8_t)seq, name, NULL, full.data(), (uint8_t)full.size());
  return std::string(line, n);
}

Frame parse_frame(const std::string &line) {
  Frame f;
  f.raw = line;
  size_t star = line.rfind('*');
  if (line.empty() || line[0] != '$' || star == std::string::npos) return f;
  std::string body = line.substr(1, star - 1);
  f.crc_ok = strtoul(line.substr(star + 1, 4).c_str(), NULL, 16) == frame_crc16(body.data(), body.size());
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t i = 0; i <= body.size(); i++) {
    if (i == body.size() || body[i] == ',') {
      parts.push_back(body.substr(start, i - start));
      start = i + 1;
    }
  }
  f.seq = atoi(parts[0].c_str());
  f.name = parts.size() > 1 ? parts[1] : "";
  size_t first = 2;
  if (f.name == "ACK" || f.name == "NAK") {
    f.request = parts.size() > 2 ? parts[2] : "";
    first = 3;
  }
  for (size_t i = first; i < parts.size(); i++)
    f.fields.push_back((int32_t)strtol(parts[i].c_str(), NULL, 10));
  return f;
}

std::vector<Frame> SimRig::take() {
  std::vector<Frame> out;
  size_t nl;
  while ((nl = board.tx.find('\n', parsed_)) != std::string::npos) {
    Frame f = parse_frame(board.tx.substr(parsed_, nl - parsed_));
    parsed_ = nl + 1;
    if (f.name != "ACK" && f.name != "NAK") log_.push_back(f);
    out.push_back(f);
  }
  return out;
}

Frame SimRig::request(const char *name, const std::vector<int32_t> &args) {
  take();
  int seq = next_seq;
  feed(encode(name, args));
  for (int waited = 0; waited <= 2000; waited++) {
    for (const Frame &f : take()) {
      if ((f.name == "ACK" || f.name == "NAK") && f.seq == seq && f.request == name) return f;
    }
    run_ms(1);
  }
  return Frame();
}

std::vector<Frame> SimRig::events(const char *name) {
  take();
  std::vector<Frame> out;
  for (const Frame &f : log_) {
    if (f.name == name) out.push_back(f);
  }
  return out;
}

Frame SimRig::last_event(const char *name) {
  std::vector<Frame> all = events(name);
  return all.empty() ? Frame() : all.back();
}

std::vector<int32_t> SimRig::status() {
  return request("STATUS").fields;
}

bool SimRig::run_until_state(int state, uint32_t max_ms) {
  take();
  size_t seen = log_.size();
  for (uint32_t t = 0; t <= max_ms; t++) {
    take();
    for (; seen < log_.size(); seen++) {
      if (log_[seen].name == "STATE" && log_[seen].fields[0] == state) return true;
    }
    if (t < max_ms) run_ms(1);
  }
  return false;
}
