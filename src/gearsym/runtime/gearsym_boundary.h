/*
 * gearsym's feasibility boundary for a TCU (Beaudoin & Boulet, conclusion): for the vehicle
 * at speed v before a shift, the largest (and the smallest, most negative) acceleration or
 * driver torque demand at which a no-jerk shift is still possible, for the shifts Theorem 1
 * (upshift off a one-way element) and Theorem 3 (power-on downshift) decide. C99, no
 * allocation, libm only. SI units; a demand is a fraction of the motor torque available
 * (1.0 = 100 %).
 *
 * "Feasible" is the verdict of gearsym check (GEARSYM_FEASIBLE; the map's feasible == 1):
 * a gear of the shift that a one-way element would lock, the motor over its speed limit in
 * gear A or a demand over 100 % before the shift is not (gearsym_shift_blocked_by);
 * with the motor braking in gear A (T_m < 0) the braking shift of scenario 3 decides (a
 * one-way element carries no negative torque; the motor's torque, power and speed limits in
 * gears A and B; a forward downshift along its construction, torque phase at gear-A speed
 * over t_tr, then the inertia phase, gear B at the shift's end, within max_sync_time,
 * numeric/regen.py); otherwise gearsym_theorem1() or gearsym_theorem3(), and gear B must
 * carry the demand at the end of the shift (the motor's torque, power and speed in gear B
 * at t_tr for Theorem 1, at t_s + t_tr for Theorem 3). As check, no verdict
 * (GEARSYM_NO_VERDICT) where the input turns backwards in gear A (r_A times the output's
 * direction < 0: a reverse gear with the vehicle moving forward), braking shifts included,
 * and where the element the theorem makes carry torque while it slips is a one-way one
 * (Theorem 1's on-coming, Theorem 3's off-going: s->one_way); gear B's and the overrides'
 * tests still make such a point infeasible.
 *
 * Theorem 1 has a closed form: every quantity check compares is affine in the acceleration
 * a_r (the exact gains SymPy derived: gearsym_cform_*_affine, gearsym_vehicle_output_torque_
 * affine) but the motor power at the end of the torque phase (Eq:Pttr), which is quadratic;
 * the boundary is one of their roots. Theorem 3's synchronisation (Eq:thm3adapt) has none in
 * a_r: the range is scanned with gearsym_theorem3() and the transition bisected to tol.
 *
 * Inputs: besides gearsym_runtime.h's rules for the constants and the motor, a case needs a
 * vehicle within the vehicle file's ranges (m 1 to 1e6 kg, r_w 0.01 to 5 m, A_f 0 to 100 m^2,
 * C_d 0 to 5, C_r 0 to 1, rho 0 to 10 kg/m^3, g 0 to 100 m/s^2, alpha -1.5 to 1.5 rad),
 * theorem GEARSYM_THEOREM_1 or _3, one_way 0 to 15, t_tr 1e-4 to 60 s, max_sync_time 1e-4 to
 * 3600 s or +INFINITY; a speed v is 0 to GEARSYM_MAX_SPEED, an acceleration within
 * +-GEARSYM_MAX_ACCEL, a demand within +-GEARSYM_MAX_DTD (a demand range whose
 * accelerations leave that one too), tol > 0 and finite. Anything else: GEARSYM_BAD_INPUT.
 *
 * Work: a verdict takes at most GEARSYM_SHIFT_VERDICT_MAX_ITERATIONS iterations (one inertia
 * phase of at most GEARSYM_MAX_STEPS steps, the rest fixed); a search at most
 * GEARSYM_SEARCH_MAX_VERDICTS verdicts (scan samples and bisections, bounded below whatever
 * tol is) whose integrations share GEARSYM_SEARCH_MAX_STEPS steps: a search that spends
 * them answers GEARSYM_NOT_DECIDED (*a = NAN). In all at most
 * GEARSYM_SEARCH_MAX_ITERATIONS iterations (gearsym_runtime.h counts them).
 */
#ifndef GEARSYM_BOUNDARY_H
#define GEARSYM_BOUNDARY_H

#include "gearsym_runtime.h"
#include "gearsym_vehicle.h"

/* Which theorem decides the shift while the motor drives (gearsym check's dispatch). */
#define GEARSYM_THEOREM_1 1 /* upshift off a one-way element */
#define GEARSYM_THEOREM_3 3 /* downshift */

/* Which of the shift's elements are one-way (they bind the braking shift, scenario 3, and
 * may lock a gear: gearsym_shift_blocked_by). */
#define GEARSYM_OFF_GOING_ONE_WAY 1
#define GEARSYM_ON_COMING_ONE_WAY 2
/* A one-way element the shift engages in neither gear would lock at gear-A or gear-B speed
 * with the output turning forward, resp. backward (<name>_idle_one_way_of(s, p) gives them
 * for the parameters p: or them into one_way). Additive: a one_way of 0 to 3 means what it
 * did. */
#define GEARSYM_IDLE_ONE_WAY_LOCKS_FORWARD 4
#define GEARSYM_IDLE_ONE_WAY_LOCKS_BACKWARD 8

/* One shift of one vehicle, as gearsym check sees it. */
typedef struct {
    const gearsym_constants *c;   /* the shift's C-form constants (<name>_constants_of) */
    const gearsym_motor *motor;
    const gearsym_vehicle *veh;
    int theorem;                  /* GEARSYM_THEOREM_1 or GEARSYM_THEOREM_3 */
    int one_way;                  /* GEARSYM_OFF_GOING_ONE_WAY | GEARSYM_ON_COMING_ONE_WAY
                                     | GEARSYM_IDLE_ONE_WAY_LOCKS_FORWARD | ..._BACKWARD */
    double t_tr;                  /* torque-transfer time, s (check's 0.2: Theorem 1's torque
                                     phase and the braking downshift's, and the end of the
                                     shift in gear B) */
    double max_sync_time;         /* s, slower synchronisation is infeasible (Theorem 3 and
                                     the braking downshift, check's --max-sync-time);
                                     +INFINITY for none */
} gearsym_shift_case;

#define GEARSYM_MAX_SPEED (500.0 / 3.6) /* m/s, gearsym check's --speed limit */
#define GEARSYM_MAX_ACCEL 1000.0        /* m/s^2 */
#define GEARSYM_MAX_DTD 10.0            /* a demand fraction: +-1000 %, check's --dtd limit */
#define GEARSYM_SCAN 64                 /* Theorem 3: samples per interval of the scan */
#define GEARSYM_MAX_BREAKS 32           /* interval ends of a search, the range's included */
#define GEARSYM_BISECTIONS 64           /* of a search's transition, at most */
#define GEARSYM_SEARCH_MAX_STEPS 4000000L /* integration steps of one search, in all */
#define GEARSYM_SHIFT_VERDICT_MAX_ITERATIONS (GEARSYM_MAX_STEPS + 80)
#define GEARSYM_SEARCH_MAX_VERDICTS                                                            \
    (1 + (GEARSYM_MAX_BREAKS - 1) * (1 + GEARSYM_SCAN + GEARSYM_BISECTIONS))
#define GEARSYM_SEARCH_MAX_ITERATIONS                                                          \
    (GEARSYM_SEARCH_MAX_STEPS + 81L * GEARSYM_SEARCH_MAX_VERDICTS)

/* Result codes of the boundary searches (or GEARSYM_BAD_INPUT, GEARSYM_NOT_DECIDED). */
#define GEARSYM_BOUNDARY_FOUND 1  /* the limit lies inside the range */
#define GEARSYM_BOUNDARY_NONE 0   /* nothing in the range is feasible; NAN written */
#define GEARSYM_BOUNDARY_AT_END 2 /* the range's end is feasible: the limit lies beyond it */

/* Driver torque demand (fraction) at speed v (m/s) and acceleration a_r (m/s^2): the motor
 * torque in gear A (gearsym_cform_stuck_A with Definition 1's wheel load) over
 * gearsym_torque_available at the gear-A input speed; NAN for an invalid input. */
double gearsym_demand_of_accel(const gearsym_constants *c, const gearsym_motor *m,
                               const gearsym_vehicle *veh, double v, double a_r);

/* Its inverse: the acceleration (m/s^2) at which the demand is dtd (fraction), from the exact
 * affine gains (gearsym_cform_stuck_A_affine, gearsym_vehicle_output_torque_affine); NAN if
 * the demand does not depend on the acceleration. */
double gearsym_accel_of_demand(const gearsym_constants *c, const gearsym_motor *m,
                               const gearsym_vehicle *veh, double v, double dtd);

/* gearsym check's verdict at speed v (m/s) and acceleration a_r (m/s^2): GEARSYM_FEASIBLE,
 * GEARSYM_INFEASIBLE, GEARSYM_NO_VERDICT, GEARSYM_NOT_APPLICABLE, GEARSYM_NOT_DECIDED (an
 * inertia phase spent GEARSYM_MAX_STEPS steps) or GEARSYM_BAD_INPUT. */
int gearsym_shift_verdict(const gearsym_shift_case *s, double v, double a_r);

/* check's overrides before the shift (its blocked_by), in its order: the first that holds
 * at speed v (m/s) and acceleration a_r (m/s^2), GEARSYM_BLOCKED_NONE where none does (the
 * theorems decide), or GEARSYM_BAD_INPUT. One-way lock: in the shift's gear A the on-coming
 * element, one-way (s->one_way), would slip the way it cannot, k_B (r_A - r_B) times the
 * output's direction > 0 (Eq:torqueOWC: it locks and carries, the shift cannot start), or
 * in gear B the off-going one, k_A (r_B - r_A) likewise (it cannot end); the output's
 * direction is v's, at v = 0 a_r's; then a one-way element of neither gear that would lock
 * (s->one_way's GEARSYM_IDLE_ONE_WAY_LOCKS_FORWARD with the output turning forward,
 * ..._BACKWARD backward). A property of the shift at every v > 0. No iteration.
 * Additive: no earlier function, code or struct field changed. */
#define GEARSYM_BLOCKED_NONE 0
#define GEARSYM_BLOCKED_ONE_WAY_LOCKS_IN_A 1 /* the map's "one-way element locks in a gear" */
#define GEARSYM_BLOCKED_ONE_WAY_LOCKS_IN_B 2 /* the same, in gear B */
#define GEARSYM_BLOCKED_MOTOR_SPEED 3        /* "motor speed": over n_max in gear A */
#define GEARSYM_BLOCKED_DEMAND 4             /* "demand over 100 %" */
#define GEARSYM_BLOCKED_IDLE_ONE_WAY_LOCKS 5 /* "one-way element of neither gear locks" */
int gearsym_shift_blocked_by(const gearsym_shift_case *s, double v, double a_r);

/*
 * The largest (gearsym_max_accel) or smallest (gearsym_min_accel) acceleration in
 * [a_lo, a_hi] (m/s^2) at which gearsym_shift_verdict() is GEARSYM_FEASIBLE, at speed v
 * (m/s), written to *a. Theorem 1 and the braking shift but a forward downshift: exact (a
 * root of the closed form); Theorem 3 and the braking downshift: within tol (m/s^2) inside
 * the feasible side. Returns GEARSYM_BOUNDARY_FOUND,
 * GEARSYM_BOUNDARY_AT_END (*a is the range's end), GEARSYM_BOUNDARY_NONE (*a = NAN),
 * GEARSYM_NOT_DECIDED (GEARSYM_SEARCH_MAX_STEPS spent; *a = NAN) or GEARSYM_BAD_INPUT (an
 * input outside the rules above, a_lo > a_hi, tol <= 0). At most
 * GEARSYM_SEARCH_MAX_ITERATIONS iterations.
 */
int gearsym_max_accel(const gearsym_shift_case *s, double v, double a_lo, double a_hi,
                      double tol, double *a);
int gearsym_min_accel(const gearsym_shift_case *s, double v, double a_lo, double a_hi,
                      double tol, double *a);

/* The same on the demand axis: the largest / smallest feasible demand (fraction) in
 * [d_lo, d_hi], tol a fraction too (max_dtd(speed) of the TCU); a value FOUND lies in
 * [d_lo, d_hi]. */
int gearsym_max_dtd(const gearsym_shift_case *s, double v, double d_lo, double d_hi,
                    double tol, double *dtd);
int gearsym_min_dtd(const gearsym_shift_case *s, double v, double d_lo, double d_hi,
                    double tol, double *dtd);

#endif
