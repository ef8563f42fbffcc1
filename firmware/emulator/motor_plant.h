/* One DC motor behind one L298N channel: first-order speed model, integrated exactly. */
#ifndef MOTOR_PLANT_H
#define MOTOR_PLANT_H

typedef enum { BRIDGE_COAST = 0, BRIDGE_FWD, BRIDGE_REV, BRIDGE_BRAKE } bridge_state_t;

typedef struct {
  double no_load_hz;  /* steady speed at full drive */
  double tau_s;       /* time constant while driven */
  double deadband;    /* drive fraction below which the shaft does not turn */
  double coast_tau_s; /* time constant with the bridge open */
  double brake_tau_s; /* time constant with the motor shorted */
} motor_params_t;

typedef struct {
  motor_params_t p;
  /* inputs, piecewise constant between two motor_plant_advance() calls */
  double en_duty; /* 0..1, fraction of time ENx is high */
  int in_a, in_b; /* IN1/IN2 (or IN3/IN4) levels */
  double supply;  /* 0..1: supply sag factor on the drive voltage */
  int stalled;    /* shaft locked */
  int reversed;   /* leads swapped at the bridge: the shaft turns against the IN pins */
  /* a hand on the shaft: it turns at hand_hz whatever the bridge does, for hand_left_s more
   * seconds, and is then held still and let go (0: no hand) */
  double hand_hz;
  double hand_left_s;
  /* state */
  double hz;    /* shaft speed, own frame (revolutions per second) */
  double turns; /* shaft angle, revolutions (signed, accumulated) */
} motor_plant_t;

bridge_state_t motor_bridge_state(const motor_plant_t *m);
const char *bridge_state_name(bridge_state_t s);
/* signed drive duty, -1..1: + forward, - reverse, 0 when braking or coasting */
double motor_signed_duty(const motor_plant_t *m);
/* the speed the shaft tends to under the present inputs and the time constant of that approach */
void motor_target(const motor_plant_t *m, double *hz_ss, double *tau_s);
/* integrate speed and angle over dt seconds with the present inputs (exact solution) */
void motor_plant_advance(motor_plant_t *m, double dt);
/* seconds until the angle first reaches `turns_goal`, assuming the present speed holds
 * (the caller re-predicts every plant period); < 0 if it is not approached */
double motor_time_to_turns(const motor_plant_t *m, double turns_goal);

/* put a hand on the shaft: turn it through `turns` revolutions (signed) in `seconds` */
void motor_hand_turn(motor_plant_t *m, double turns, double seconds);

/* ball clamped between the shafts: pull the spin-frame speeds together at rate k (1/s) */
void ball_couple(motor_plant_t *a, motor_plant_t *b, double k, double dt);

#endif
