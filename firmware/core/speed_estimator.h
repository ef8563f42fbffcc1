// Shaft speed from encoder edge timestamps, averaged over the edges of each control period.
#ifndef SPEED_ESTIMATOR_H
#define SPEED_ESTIMATOR_H

#include <stdint.h>

// One encoder input as the board layer captured it (interrupts off while copying).
struct EncoderSnapshot {
  uint16_t edges;         // rising edges since boot (wraps)
  uint32_t last_edge_us;  // microsecond timebase at the newest edge
};

class SpeedEstimator {
 public:
  // ppr = rising edges per revolution (> 0).
  void reset(uint8_t ppr);

  // Speed in mHz at now_us, 0..RIG_SPEED_MAX_MHZ, unsigned (a single-channel encoder has no direction).
  uint32_t operator()(const EncoderSnapshot &snap, uint32_t now_us);

  uint32_t speed_mhz() const { return speed_mhz_; }
  // Whether the last call saw new edges.
  bool fresh() const { return fresh_; }

 private:
  uint32_t mhz_us_per_edge_;      // 1e9 / ppr
  uint32_t fastest_us_per_edge_;  // n edges within n times this read as RIG_SPEED_MAX_MHZ
  uint32_t ref_us_;               // the reference edge: the newest edge of an earlier period
  uint16_t ref_edges_;
  uint8_t primed_;  // ref_edges_ holds a real count (edges before reset() don't count)
  uint8_t have_ref_;
  uint8_t fresh_;
  uint32_t speed_mhz_;
};

#endif
