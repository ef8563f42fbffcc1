/* DC motor + L298N channel model (pure maths, no simulator calls).
 *
 * Bridge (L298N truth table, EN = enable duty d, IN pins a/b):
 *   d > 0, a = 1, b = 0  forward       d > 0, a = 0, b = 1  reverse
 *   d > 0, a = b         brake (both outputs at the same rail: motor shorted, fast stop)
 *   d = 0                coast (outputs off: only friction slows the shaft)
 * Leads reversed at the outputs: the same, with forward and reverse turning the other way.
 * Drive voltage fraction u = d * supply (supply = 1 nominal, < 1 when the supply sags).
 *
 * Speed, first order (averaged over the PWM period):
 *   dw/dt = (w_ss - w) / tau
 *   driven:  w_ss = +-no_load_hz * (|u| - deadband) / (1 - deadband), 0 while |u| <= deadband,
 *            tau = tau_s. So the duty that holds f Hz is deadband + (1 - deadband) * f / no_load_hz
 *            (60 + 37.6 * f per mille with the defaults: the firmware's feed-forward).
 *   brake:   w_ss = 0, 1/tau = d / brake_tau_s + (1 - d) / coast_tau_s (shorted for the
 *            fraction d of each PWM period, open for the rest)
 *   coast:   w_ss = 0, tau = coast_tau_s
 *   stalled: shaft locked, w = 0.
 *   hand:    w_ss = hand_hz, tau = HAND_TAU_S, whatever the bridge does (a hand turning the shaft
 *            overpowers a gentle drive and the motor's friction); at its end the hand stops the
 *            shaft (w = 0) and lets go.
 * With the inputs constant between two calls the exact solution is used:
 *   w(t)     = w_ss + (w0 - w_ss) e^(-t/tau)
 *   turns(t) = turns0 + w_ss t + (w0 - w_ss) tau (1 - e^(-t/tau))
 * so neither speed nor angle depends on the integration step. */
#include <math.h>

#include "motor_plant.h"

#define HAND_TAU_S 0.01 /* a hand brings the shaft to its pace within a few hundredths of a second */

bridge_state_t motor_bridge_state(const motor_plant_t *m) {
  if (m->en_duty <= 0.0) return BRIDGE_COAST;
  if (m->in_a == m->in_b) return BRIDGE_BRAKE;
  return m->in_a ? BRIDGE_FWD : BRIDGE_REV;
}

const char *bridge_state_name(bridge_state_t s) {
  static const char *names[] = {"coast", "fwd", "rev", "brake"};
  return names[s];
}

double motor_signed_duty(const motor_plant_t *m) {
  switch (motor_bridge_state(m)) {
    case BRIDGE_FWD:
      return m->en_duty;
    case BRIDGE_REV:
      return -m->en_duty;
    default:
      return 0.0;
  }
}

void motor_target(const motor_plant_t *m, double *hz_ss, double *tau_s) {
  if (m->hand_left_s > 0.0) {
    *hz_ss = m->hand_hz;
    *tau_s = HAND_TAU_S;
    return;
  }
  bridge_state_t s = motor_bridge_state(m);
  *hz_ss = 0.0;
  *tau_s = m->p.coast_tau_s;
  if (s == BRIDGE_FWD || s == BRIDGE_REV) {
    double u = m->en_duty * m->supply;
    double db = m->p.deadband;
    double sign = (s == BRIDGE_FWD) != (m->reversed != 0) ? 1.0 : -1.0;
    if (u > db) *hz_ss = m->p.no_load_hz * (u - db) / (1.0 - db) * sign;
    *tau_s = m->p.tau_s;
  } else if (s == BRIDGE_BRAKE) {
    double d = m->en_duty;
    *tau_s = 1.0 / (d / m->p.brake_tau_s + (1.0 - d) / m->p.coast_tau_s);
  }
}

static void advance_to_target(motor_plant_t *m, double dt) {
  double w_ss, tau;
  motor_target(m, &w_ss, &tau);
  double decay = exp(-dt / tau);
  double w0 = m->hz;
  m->turns += w_ss * dt + (w0 - w_ss) * tau * (1.0 - decay);
  m->hz = w_ss + (w0 - w_ss) * decay;
}

void motor_plant_advance(motor_plant_t *m, double dt) {
  if (dt <= 0.0) return;
  if (m->hand_left_s > 0.0) {
    double held = dt < m->hand_left_s ? dt : m->hand_left_s;
    if (!m->stalled) advance_to_target(m, held);
    m->hand_left_s -= held;
    dt -= held;
    if (m->hand_left_s <= 0.0) {
      m->hand_left_s = 0.0;
      m->hz = 0.0; /* the hand stops the shaft before letting go */
    }
    if (dt <= 0.0) return;
  }
  if (m->stalled) {
    m->hz = 0.0;
    return;
  }
  advance_to_target(m, dt);
}

void motor_hand_turn(motor_plant_t *m, double turns, double seconds) {
  m->hand_hz = turns / seconds;
  m->hand_left_s = seconds;
}

/* Newton on f(t) = turns(t) - goal, f' = w(t). Started at the constant-speed guess, the
 * iteration stays on the root's near side whether the shaft speeds up (f convex) or slows
 * down (f concave), so it converges monotonically. */
double motor_time_to_turns(const motor_plant_t *m, double turns_goal) {
  double delta = turns_goal - m->turns;
  double w0 = m->hz;
  if (m->stalled || w0 == 0.0 || (delta > 0) != (w0 > 0)) return -1.0;
  double w_ss, tau;
  motor_target(m, &w_ss, &tau);
  double t = delta / w0;
  for (int i = 0; i < 6; i++) {
    double decay = exp(-t / tau);
    double f = w_ss * t + (w0 - w_ss) * tau * (1.0 - decay) - delta;
    double w = w_ss + (w0 - w_ss) * decay;
    if (w == 0.0 || (w > 0) != (w0 > 0))
      return -1.0; /* the shaft stops or turns back before reaching the goal */
    double step = f / w;
    t -= step;
    if (fabs(step) < 1e-12) break;
  }
  return t > 0 ? t : 0.0;
}

/* Spin frame: s_A = w_A, s_B = -w_B (motor B faces motor A). The ball adds
 *   ds_A/dt = k (s_B - s_A),  ds_B/dt = k (s_A - s_B)
 * whose exact solution keeps the mean and shrinks the difference by e^(-2 k dt). Applied after
 * each motor's own step (operator splitting, error O(k dt^2) with dt = one plant period);
 * the angle change of the coupling within one step is below 1e-6 turns and is not added.
 * A stalled shaft holds the ball: the other one is pulled towards 0 at rate k. */
void ball_couple(motor_plant_t *a, motor_plant_t *b, double k, double dt) {
  if (k <= 0.0 || dt <= 0.0) return;
  if (a->hand_left_s > 0.0 || b->hand_left_s > 0.0) return; /* a hand sets the pace, not the ball */
  double sa = a->hz, sb = -b->hz;
  if (a->stalled && b->stalled) return;
  if (a->stalled) {
    sb *= exp(-k * dt);
  } else if (b->stalled) {
    sa *= exp(-k * dt);
  } else {
    double mean = 0.5 * (sa + sb);
    double half_diff = 0.5 * (sa - sb) * exp(-2.0 * k * dt);
    sa = mean + half_diff;
    sb = mean - half_diff;
  }
  a->hz = sa;
  b->hz = -sb;
}
