// Speed PI controller with setpoint weighting and clamping anti-windup, in integer units.
//
//   u = ff(r) + kp · (b·r − y) + ki · Σ (r − y) · T        (T = 1 / RIG_TICK_HZ)
//
// The feed-forward ff(r) carries most of the duty the target needs. Setpoint weighting (b < 1;
// K. J. Åström, T. Hägglund, "Advanced PID Control", ISA 2006, on setpoint weighting) keeps
// the P kick at a step of r small, so the spin-up is shaped by the feed-forward and the slew
// limit rather than by an error spike that the integrator would then unwind as overshoot.
// The integrator sees the full error r − y, so the steady state is exact whatever b is; it then
// holds kp·(1 − b)·r plus the feed-forward's model error.
// Fixed point, not float: every quantity is an exact integer in these units, and avr-gcc's
// soft-float would cost 1-2 KB of the 16 KB flash budget. The products fit 32 bits because the
// inputs are bounded: |r| <= max_mhz, |y| <= RIG_SPEED_MAX_MHZ (the estimator caps it), so
// |e| <= 140000 mHz, ki·e + the integral's bound < 2^31 and kp·e < 2^31 at the spec's largest gains.
// Units: kp [‰/Hz] · e [mHz] = 1e-6 of full duty = ppm, directly. The integral is kept as
// Σ ki·e (ppm · RIG_TICK_HZ) so no fraction is lost per tick, and divided on use.
// Anti-windup by clamping (conditional integration): the integral does not grow while the
// output is pinned at a limit, or held back by the slew limiter, in the direction the error
// pushes; it is also bounded to ± full duty.
#include "pi_controller.h"

#include "fw_defaults.h"
#include "protocol_gen.h"

static const int32_t INTEGRAL_MAX = RIG_DUTY_FULL * RIG_TICK_HZ;
static const int64_t ERROR_MAX = PROTO_CFG_MAX_MHZ_MAX + RIG_SPEED_MAX_MHZ, INT32_TOP = 0x7FFFFFFFL;
static_assert(PROTO_CFG_KI_MAX * ERROR_MAX + INTEGRAL_MAX <= INT32_TOP &&
                  PROTO_CFG_KP_MAX * ERROR_MAX <= INT32_TOP,
              "the PI's products must fit 32 bits");

int32_t PiController::integral_ppm() const {
  return integral_ / RIG_TICK_HZ;
}

int32_t PiController::operator()(int32_t target_mhz, int32_t speed_mhz, int32_t ff_ppm, int32_t lo,
                                 int32_t hi, int8_t cut) {
  int32_t error = target_mhz - speed_mhz;
  int8_t push = error > 0 ? 1 : (error < 0 ? -1 : 0);
  if (push != pinned_ && push != cut) {
    integral_ += (int32_t)ki * error;
    if (integral_ > INTEGRAL_MAX) integral_ = INTEGRAL_MAX;
    if (integral_ < -INTEGRAL_MAX) integral_ = -INTEGRAL_MAX;
  }
  int32_t u = ff_ppm + (int32_t)kp * ((int32_t)b_pm * target_mhz / 1000 - speed_mhz) + integral_ppm();
  pinned_ = u >= hi ? 1 : (u <= lo ? -1 : 0);
  if (pinned_ > 0) return hi;
  if (pinned_ < 0) return lo;
  return u;
}
