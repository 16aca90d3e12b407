// Copied by gearsym from gearsym/runtime/gearsym_runtime.h (hand-written, shipped once). Do not edit: regenerate with `make generate`.
/*
 * gearsym's C runtime: the hand-written numerics of the no-jerk checks, shared by every
 * generated architecture (Beaudoin & Boulet). C99, no allocation, libm only. SI units.
 *
 * Theorem 1 (off-going one-way element, upshift) and Theorem 3 (torque-limited power-on
 * downshift) on the C-form constants that an architecture's <name>_constants_of() fills.
 */
#ifndef GEARSYM_RUNTIME_H
#define GEARSYM_RUNTIME_H

#include "gearsym_cform.h"

/* Motor limits: T_avail(w) = min(T_max, P_max / w), speed limit w_max (rad/s). */
typedef struct {
    double P_max;
    double T_max;
    double w_max;
} gearsym_motor;

/* Result codes of the checks. */
#define GEARSYM_FEASIBLE 1
#define GEARSYM_INFEASIBLE 0
#define GEARSYM_NO_VERDICT (-1)     /* a sign condition of the sufficiency proof fails */
#define GEARSYM_NOT_APPLICABLE (-2) /* Theorem 3's premise fails: under every motor torque
                                       the limits allow (the held-torque law) the off-going
                                       friction element would have to drive along the
                                       inertia phase */
#define GEARSYM_BAD_INPUT (-3)      /* an input or motor limit is NaN or infinite (a motor
                                       limit may be +INFINITY: no limit) */

/* min(T_max, P_max / w), T_max for w <= 0; NAN for a NAN speed. */
double gearsym_torque_available(const gearsym_motor *m, double w);

/* Lambert W on branch 0 or -1 (initial guess and Halley steps); NAN outside the real domain
 * or for a NAN z; W_0(+INFINITY) = +INFINITY. */
double gearsym_lambert_w(double z, int branch);

/* First t > 0 with c0 + c1 t + c2 exp(-k t) = 0 (Eq:thm3adapt), or -1 if there is none or
 * k <= 0. Continuous in c1 through 0. */
double gearsym_lambert_time(double c0, double c1, double c2, double k);

/* (exp(x) - 1)/x and (exp(x) - 1 - x)/x^2, continued at x = 0 (theorems.phi1, phi2). */
double gearsym_phi1(double x);
double gearsym_phi2(double x);

/* f(t) = f0 + f1 t phi1(-k t) + f2 t^2 phi2(-k t), f = {f0, f1, f2, k}: input minus gear-B
 * speed along Theorem 3's inertia phase, regular in k >= 0; writes f'(t) to *df if not NULL. */
double gearsym_sync_residual(const double f[4], double t, double *df);

/* First t > 0 with f(t) = 0 (gearsym_sync_residual), or -1 if there is none or k < 0.
 * Whether there is one is decided in closed form (f'' has one sign); the root is that of the
 * second-order expansion (exact at k = 0, no damping) polished by Halley steps, or where
 * they do not converge to the first root, the Lambert root (gearsym_lambert_time). */
double gearsym_sync_time(double f0, double f1, double f2, double k);

/*
 * Theorem 1: the motor power needed at the end of a torque phase of duration t_tr, the input
 * still at gear-A speed and the off-going element released (Eq:Pttr, adapted), against the
 * motor limit. w_out0, a_out: output-shaft speed (rad/s) and acceleration (rad/s^2) at the
 * start; T_o: wheel load torque (N m). Writes the required power and the limit (W).
 */
int gearsym_theorem1(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                     double a_out, double T_o, double t_tr, double *P_required,
                     double *P_limit);

/*
 * Theorem 3: inertia phase of a power-on downshift from gear-A speed under the largest
 * admissible motor torque; writes the synchronisation time t_s (s), or -1 if none: the first
 * root of Eq:thm3adapt where the closed form's premises hold along it (output not slowing
 * down, T_max w_sync <= P_max, T_max keeps the off-going element braking), elsewhere the
 * time under the held-torque law, T_avail(w) lowered where the off-going friction element
 * would drive (Dormand-Prince with error control, as numeric/theorem3.py held_torque_batch).
 */
int gearsym_theorem3(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                     double a_out, double T_o, double *t_s);

/*
 * The same in two parts, for a control unit that checks one shift with one motor often:
 * gearsym_theorem3_prepare() does the per-shift work once (the sign conditions, the sync
 * coefficients' and the off-going torque's gains at T_max, all SymPy's), returning 0, or the
 * result code every call would give; gearsym_theorem3_planned() then decides one scenario,
 * exactly as gearsym_theorem3. The plan refers to *c, which must outlive it.
 */
typedef struct {
    const gearsym_constants *c;
    gearsym_motor m;
    int status;         /* 0, GEARSYM_NO_VERDICT or GEARSYM_BAD_INPUT for every scenario */
    double f[3][4];     /* f0, f1, f2 = [0] + [1] w_out0 + [2] a_out + [3] T_o */
    double k;           /* decay rate of the inertia phase, 1/s */
    double sign;        /* sign(k_A): the off-going element's slip direction */
    double alpha[4];    /* sign T_A at t = 0 along the phase: [0] + [1] w_out0 + ... */
    double gamma;       /* sign dT_A/dw_in */
} gearsym_theorem3_plan;

int gearsym_theorem3_prepare(const gearsym_constants *c, const gearsym_motor *m,
                             gearsym_theorem3_plan *p);
int gearsym_theorem3_planned(const gearsym_theorem3_plan *p, double w_out0, double a_out,
                             double T_o, double *t_s);

#endif
