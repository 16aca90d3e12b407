/*
 * gearsym's C runtime: the hand-written numerics of the no-jerk checks, shared by every
 * generated architecture (Beaudoin & Boulet). C99, no allocation, libm only. SI units.
 *
 * Theorem 1 (off-going one-way element, upshift) and Theorem 3 (torque-limited power-on
 * downshift) on the C-form constants that an architecture's <name>_constants_of() fills.
 *
 * Inputs (a TCU's values are untrusted too): every function checks every constant and
 * argument before it computes. A NULL pointer, a NaN or infinite value, or one outside the
 * ranges below gives GEARSYM_BAD_INPUT (functions returning a double: NAN), never a verdict:
 *   constants   gearsym_constants_valid(): all finite, |x| <= GEARSYM_MAX_CONSTANT, I_in and
 *               I_out > 0, the reduced mass matrix positive definite, the damping matrix
 *               positive semi-definite, F > 0, r_A and r_B non-zero (the file's rules, as
 *               gearsym check applies them: numeric/setup.py check_shift);
 *   motor       gearsym_motor_valid(): P_max in [1, 1e8] W or +INFINITY, T_max in [0.01, 1e6]
 *               N m, w_max in [0.1, 1.1e5] rad/s or +INFINITY;
 *   scenario    |w_out0| <= 1e7 rad/s, |a_out| <= 1e7 rad/s^2, |T_o| <= 1e10 N m,
 *               t_tr in [1e-4, 60] s.
 *
 * Work (a TCU cannot wait): every loop has a fixed bound. One "iteration" is one
 * Dormand-Prince step attempt (7 right-hand sides), one Halley or Newton step, one bisection
 * or one scan sample; each function's worst case is its *_MAX_ITERATIONS below. An
 * integration that spends GEARSYM_MAX_STEPS steps before an end (a stiff inertia phase:
 * steps of nanoseconds) answers GEARSYM_NOT_DECIDED, as numeric/theorem3.py and regen.py do
 * (HELD_MAX_STEPS, MAX_STEPS). Compiled with -DGEARSYM_COUNT_ITERATIONS, every iteration
 * increments the global gearsym_iterations (for tests; not thread-safe, off by default).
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
#define GEARSYM_BAD_INPUT (-3)      /* a NULL pointer, or a constant, motor limit or argument
                                       NaN, infinite or out of range (see above; P_max and
                                       w_max may be +INFINITY: no limit) */
#define GEARSYM_NOT_DECIDED (-4)    /* an inertia phase's integration spent GEARSYM_MAX_STEPS
                                       steps before an end (no verdict), or a boundary search
                                       its GEARSYM_SEARCH_MAX_STEPS */

/* The work bounds. */
#define GEARSYM_MAX_STEPS 20000     /* Dormand-Prince step attempts of one inertia phase (the
                                       60 s horizon at the 0.01 s largest step takes 6,000) */
#define GEARSYM_MAX_CONSTANT 1e15   /* largest magnitude of a C-form constant */
#define GEARSYM_LAMBERT_W_MAX_ITERATIONS 4
#define GEARSYM_LAMBERT_TIME_MAX_ITERATIONS 2
#define GEARSYM_SYNC_TIME_MAX_ITERATIONS 12
#define GEARSYM_THEOREM1_MAX_ITERATIONS 0
#define GEARSYM_THEOREM3_MAX_ITERATIONS                                                        \
    (GEARSYM_SYNC_TIME_MAX_ITERATIONS + GEARSYM_MAX_STEPS + 4)

#ifdef GEARSYM_COUNT_ITERATIONS
extern unsigned long gearsym_iterations;
#define GEARSYM_COUNT() (++gearsym_iterations)
#else
#define GEARSYM_COUNT() ((void)0)
#endif

/* Whether the constants obey the rules above (1) or not (0; NULL: 0). */
int gearsym_constants_valid(const gearsym_constants *c);

/* Whether the motor limits are in their ranges (1) or not (0; NULL: 0). */
int gearsym_motor_valid(const gearsym_motor *m);

/*
 * One Dormand-Prince 5(4) step of w' = f(law, t, w) from (t, w), d = f(law, t, w), of size h:
 * writes w(t + h) to *w1 and its slope to *d1 and returns the error norm under rtol, atol
 * (<= 1: accept; not finite: the step failed). NAN for a NULL pointer or a non-finite
 * argument. The one stepper of the inertia phases (held torque here, the braking downshift
 * in gearsym_boundary.c), as numeric/ode.py dopri.
 */
typedef double (*gearsym_rhs)(const void *law, double t, double w);
double gearsym_dopri_step(gearsym_rhs f, const void *law, double t, double w, double d,
                          double h, double rtol, double atol, double *w1, double *d1);

/* The next step size after a step of size h with error norm err (numeric/ode.py next_step). */
double gearsym_next_step(double h, double err);

/* The fraction of a step of size h where the cubic Hermite interpolant of an increasing y
 * (y0 < 0 <= y1, slopes d0, d1) reaches 0, by 4 Newton steps (numeric/ode.py cross); NAN for
 * a non-finite argument. */
double gearsym_hermite_zero(double y0, double d0, double y1, double d1, double h);

/* min(T_max, P_max / w), T_max for w <= 0; NAN for a NAN speed or an invalid motor. */
double gearsym_torque_available(const gearsym_motor *m, double w);

/* Lambert W on branch 0 or -1 (initial guess and Halley steps); NAN outside the real domain
 * or for a NAN z; W_0(+INFINITY) = +INFINITY. */
double gearsym_lambert_w(double z, int branch);

/* First t > 0 with c0 + c1 t + c2 exp(-k t) = 0 (Eq:thm3adapt), or -1 if there is none, it
 * is not finite in double precision, or k <= 0. Continuous in c1 through 0. */
double gearsym_lambert_time(double c0, double c1, double c2, double k);

/* (exp(x) - 1)/x and (exp(x) - 1 - x)/x^2, continued at x = 0 (theorems.phi1, phi2); no
 * iteration, NAN for a NAN x. */
double gearsym_phi1(double x);
double gearsym_phi2(double x);

/* f(t) = f0 + f1 t phi1(-k t) + f2 t^2 phi2(-k t), f = {f0, f1, f2, k}: input minus gear-B
 * speed along Theorem 3's inertia phase, regular in k >= 0; writes f'(t) to *df if not NULL.
 * No iteration; NAN for a NULL f. */
double gearsym_sync_residual(const double f[4], double t, double *df);

/* First t > 0 with f(t) = 0 (gearsym_sync_residual), or -1 if there is none (or none finite
 * in double precision) or k < 0.
 * Whether there is one is decided in closed form (f'' has one sign); the root is that of the
 * second-order expansion (exact at k = 0, no damping) polished by Halley steps, or where
 * they do not converge to the first root, the Lambert root (gearsym_lambert_time). */
double gearsym_sync_time(double f0, double f1, double f2, double k);

/*
 * Theorem 1: the motor power needed at the end of a torque phase of duration t_tr, the input
 * still at gear-A speed and the off-going element released (Eq:Pttr, adapted), against the
 * motor limit. w_out0, a_out: output-shaft speed (rad/s) and acceleration (rad/s^2) at the
 * start; T_o: wheel load torque (N m). Writes the required power and the limit (W). A required
 * power or torque that is not finite (absurd, though finite, inputs) is GEARSYM_BAD_INPUT, never
 * a verdict. No iteration.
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
 * would drive (Dormand-Prince with error control, as numeric/theorem3.py held_torque_batch):
 * GEARSYM_NOT_DECIDED where that integration spends GEARSYM_MAX_STEPS steps first.
 * Where the law held the motor at the off-going element's zero torque, did not synchronise
 * within n_max, and the shift fails early_on_coming_slows_held_input (an early on-coming
 * torque may do better), the vertex law decides instead (numeric/vertex_law.py: the
 * on-coming friction element free to slip, the largest w_in' over the admissible
 * (T_m, T_A, T_B), integrated the same way; GEARSYM_NOT_APPLICABLE where somewhere no
 * actuation is admissible); GEARSYM_NO_VERDICT where it does not apply (C5, C7 or C8 zero, or
 * a tie-up of the two elements speeds the input). The two integrations share the step
 * budget. At most GEARSYM_THEOREM3_MAX_ITERATIONS iterations.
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
    int held_slows;     /* early_on_coming_slows_held_input holds (else an infeasible
                           outcome of the held law is the vertex law's, or
                           GEARSYM_NO_VERDICT) */
} gearsym_theorem3_plan;

int gearsym_theorem3_prepare(const gearsym_constants *c, const gearsym_motor *m,
                             gearsym_theorem3_plan *p);
/* As gearsym_theorem3, at most GEARSYM_THEOREM3_MAX_ITERATIONS; a plan that
 * gearsym_theorem3_prepare did not fill (NULL, or its status BAD_INPUT) gives BAD_INPUT. */
int gearsym_theorem3_planned(const gearsym_theorem3_plan *p, double w_out0, double a_out,
                             double T_o, double *t_s);

/* gearsym_theorem3 with a step budget shared between calls (a boundary search's): its
 * integration takes at most min(GEARSYM_MAX_STEPS, *steps_left) steps and subtracts those it
 * took from *steps_left; GEARSYM_NOT_DECIDED where they run out first. *steps_left < 0 or a
 * NULL steps_left: GEARSYM_BAD_INPUT. */
int gearsym_theorem3_within(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                            double a_out, double T_o, long *steps_left, double *t_s);
/* gearsym_theorem3_within with a synchronisation slower than max_sync_time (s, > 0, or
 * +INFINITY: none) infeasible (t_s still written): where the held-torque law synchronises
 * too slowly at the off-going element's zero torque, the vertex law decides, as
 * numeric/theorem3.py theorem3_batch(max_sync_time=...). max_sync_time NAN or <= 0:
 * GEARSYM_BAD_INPUT. */
int gearsym_theorem3_max_sync_within(const gearsym_constants *c, const gearsym_motor *m,
                                     double w_out0, double a_out, double T_o,
                                     double max_sync_time, long *steps_left, double *t_s);
/* gearsym_theorem3_within for a shift whose on-coming element is one-way: it carries no
 * torque while it slips, so the early on-coming torque that makes the held law's infeasible
 * outcome GEARSYM_NO_VERDICT (early_on_coming_slows_held_input failing) does not exist, and
 * that outcome stays GEARSYM_INFEASIBLE. */
int gearsym_theorem3_one_way_within(const gearsym_constants *c, const gearsym_motor *m,
                                    double w_out0, double a_out, double T_o, long *steps_left,
                                    double *t_s);

#endif
