// Copied by gearsym from gearsym/runtime/gearsym_boundary.c (hand-written, shipped once). Do not edit: regenerate with `make generate`.
#include <math.h>
#include <stddef.h>

#include "gearsym_boundary.h"

#define GEARSYM_DEMAND_SLACK 1e-9 /* check: a demand over 1 + 1e-9 is over 100 % */
#define GEARSYM_EDGE 1e-12        /* see add_break */

/* The scenario of gearsym check (numeric/adapters.py scenario) at speed v, acceleration a. */
typedef struct {
    double w_out0, a_out, T_o, T_m0, T_A0, w_in0, avail0, dtd;
} scenario;

static void scenario_of(const gearsym_shift_case *s, double v, double a, scenario *sc)
{
    const gearsym_constants *c = s->c;
    double A[2];
    sc->w_out0 = c->F * v / s->veh->r_w;
    sc->a_out = c->F * a / s->veh->r_w;
    sc->T_o = gearsym_vehicle_output_torque(s->veh, v, a);
    gearsym_cform_stuck_A(c, sc->w_out0, sc->a_out, sc->T_o, A);
    sc->T_m0 = A[GEARSYM_STUCK_A_T_M];
    sc->T_A0 = A[GEARSYM_STUCK_A_T_A];
    sc->w_in0 = c->r_A * sc->w_out0;
    sc->avail0 = gearsym_torque_available(s->motor, sc->w_in0);
    sc->dtd = sc->T_m0 / sc->avail0;
}

/* ---------------------------------------------------------------- the braking downshift */
#define GEARSYM_REGEN_RTOL 1e-10   /* numeric/regen.py RTOL, ATOL, MAX_STEP, HORIZON */
#define GEARSYM_REGEN_ATOL 1e-9
#define GEARSYM_REGEN_MAX_STEP 0.05
#define GEARSYM_REGEN_HORIZON 60.0

/* The off-going element released (T_A = 0), the on-coming one slipping: w_in' and T_B affine
 * in (w_in, w_out, T_m), a_out and T_o folded into the offsets (gearsym_cform_transfer_affine;
 * numeric/regen.py _gains). */
typedef struct {
    double d0, dw, dO, dT; /* w_in' = d0 + dw w_in + dO w_out + dT T_m */
    double b0, bw, bO, bT; /* T_B = b0 + bw w_in + bO w_out + bT T_m */
    double s_B, w_out0, a_out;
    const gearsym_motor *m;
} regen_law;

static double sign_of(double x)
{
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

/* numeric/regen.py inertia_torque: the largest motor torque within T_avail(w) that keeps
 * sign(k_B) T_B <= 0; *admissible = 0 where none does. */
static double inertia_torque(const regen_law *L, double t, double w, int *admissible)
{
    const double avail = gearsym_torque_available(L->m, w);
    const double p = L->s_B * (L->b0 + L->bw * w + L->bO * (L->w_out0 + L->a_out * t));
    const double q = L->s_B * L->bT, tol = 1e-9 * (1.0 + fabs(L->b0));
    if (q > 0.0) {
        const double hi = avail < -p / q ? avail : -p / q;
        *admissible = hi >= -avail - tol;
        return hi;
    }
    if (q < 0.0) {
        *admissible = -p / q <= avail + tol;
        return avail;
    }
    *admissible = p <= tol;
    return avail;
}

static double regen_rhs(const regen_law *L, double t, double w)
{
    int ok;
    return L->d0 + L->dw * w + L->dO * (L->w_out0 + L->a_out * t)
           + L->dT * inertia_torque(L, t, w, &ok);
}

static double regen_rhs_of(const void *law, double t, double w)
{
    return regen_rhs((const regen_law *)law, t, w);
}

#define GEARSYM_REGEN_SYNC 1   /* w_in reached r_B w_out(t) */
#define GEARSYM_REGEN_CAP 2    /* the motor reached its speed limit first */
#define GEARSYM_REGEN_NEVER 0  /* the vehicle stopped or the horizon passed first */
#define GEARSYM_REGEN_DRIVES 3 /* no admissible motor torque */
#define GEARSYM_REGEN_SPENT 4  /* the step budget ran out first */

/* The inertia phase from w_in = w1 at t = t_tr (numeric/regen.py _inertia, the same method,
 * tolerances, step rule and events: gearsym_dopri_step, gearsym_next_step,
 * gearsym_hermite_zero of gearsym_runtime.h), the time of its end in *t_end; at most
 * min(GEARSYM_MAX_STEPS, *steps_left) step attempts, subtracted from *steps_left. */
static int regen_inertia(const regen_law *L, double r_B, double t_tr, double w1,
                         long *steps_left, double *t_end)
{
    const double w_max = L->m->w_max;
    double horizon = GEARSYM_REGEN_HORIZON, t = t_tr, w = w1, d, h = 1e-3;
    long budget = *steps_left < GEARSYM_MAX_STEPS ? *steps_left : GEARSYM_MAX_STEPS, taken = 0;
    int ok, how;
    if (L->a_out < 0.0 && -L->w_out0 / L->a_out < horizon) {
        horizon = -L->w_out0 / L->a_out; /* the vehicle stops */
    }
    inertia_torque(L, t, w, &ok);
    if (!ok) {
        return GEARSYM_REGEN_DRIVES;
    }
    if (t >= horizon - 1e-12) {
        return GEARSYM_REGEN_NEVER;
    }
    d = regen_rhs(L, t, w);
    for (;;) {
        double w_new, d_new, err, gap0, gap1, s_sync, s_cap, hh = h;
        if (taken >= budget) {
            how = GEARSYM_REGEN_SPENT;
            break;
        }
        ++taken;
        if (hh > GEARSYM_REGEN_MAX_STEP) {
            hh = GEARSYM_REGEN_MAX_STEP;
        }
        if (hh > horizon - t) {
            hh = horizon - t;
        }
        err = gearsym_dopri_step(regen_rhs_of, L, t, w, d, hh, GEARSYM_REGEN_RTOL,
                                 GEARSYM_REGEN_ATOL, &w_new, &d_new);
        h = gearsym_next_step(hh, err);
        if (!isfinite(err)) {
            how = GEARSYM_REGEN_NEVER;
            break;
        }
        if (!(err <= 1.0)) {
            continue;
        }
        gap0 = w - r_B * (L->w_out0 + L->a_out * t);
        gap1 = w_new - r_B * (L->w_out0 + L->a_out * (t + hh));
        s_sync = (gap0 < 0.0 && gap1 >= 0.0)
                     ? gearsym_hermite_zero(gap0, d - r_B * L->a_out, gap1,
                                            d_new - r_B * L->a_out, hh)
                     : INFINITY;
        s_cap = (w < w_max && w_new >= w_max)
                    ? gearsym_hermite_zero(w - w_max, d, w_new - w_max, d_new, hh)
                    : INFINITY;
        if (isfinite(s_sync) && s_sync <= s_cap) {
            *t_end = t + s_sync * hh;
            how = GEARSYM_REGEN_SYNC;
            break;
        }
        if (isfinite(s_cap)) {
            *t_end = t + s_cap * hh;
            how = GEARSYM_REGEN_CAP;
            break;
        }
        t += hh;
        w = w_new;
        d = d_new;
        inertia_torque(L, t, w, &ok);
        if (!ok) {
            how = GEARSYM_REGEN_DRIVES;
            break;
        }
        if (t >= horizon - 1e-12) {
            how = GEARSYM_REGEN_NEVER;
            break;
        }
    }
    *steps_left -= taken;
    return how;
}

static int over_limit(const gearsym_motor *m, double w, double T_m)
{
    return fabs(T_m) > gearsym_torque_available(m, w) * (1.0 + GEARSYM_DEMAND_SLACK);
}

#define GEARSYM_REGEN_BISECTIONS 60 /* numeric/regen.py BISECTIONS */

static int gear_B_over(const gearsym_shift_case *s, const scenario *sc, double w_out)
{
    double B[2];
    gearsym_cform_stuck_B(s->c, w_out, sc->a_out, sc->T_o, B);
    return over_limit(s->motor, s->c->r_B * w_out, B[GEARSYM_STUCK_B_T_M]);
}

/* numeric/regen.py _later_end: gear B over its limit at the earliest end *t_s, the vehicle
 * slowing; a later end at an output speed bisected in [w1 / r_B, w_out(*t_s)], the motor
 * waiting at w* = r_B w_out*, the hold torque and T_B's sign checked on [t_tr, t*]. Returns 1
 * and the new end in *t_s, 0 if there is none. */
static int later_end(const gearsym_shift_case *s, const scenario *sc, const regen_law *L,
                     double w1, double *t_s)
{
    const double r_B = s->c->r_B;
    double good = w1 / r_B, bad = sc->w_out0 + sc->a_out * *t_s, t_star, w_star, ends[2];
    int i;
    if (gear_B_over(s, sc, good) || !(good < bad)) {
        return 0;
    }
    for (i = 0; i < GEARSYM_REGEN_BISECTIONS; ++i) {
        const double mid = 0.5 * (good + bad);
        GEARSYM_COUNT();
        if (!gear_B_over(s, sc, mid)) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    t_star = (good - sc->w_out0) / sc->a_out;
    w_star = r_B * good;
    ends[0] = s->t_tr;
    ends[1] = t_star;
    for (i = 0; i < 2; ++i) {
        const double w_out = sc->w_out0 + sc->a_out * ends[i];
        const double T_h = -(L->d0 + L->dw * w_star + L->dO * w_out) / L->dT;
        const double T_Bh = L->b0 + L->bw * w_star + L->bO * w_out + L->bT * T_h;
        if (over_limit(s->motor, w_star, T_h) ||
            L->s_B * T_Bh > GEARSYM_DEMAND_SLACK * (1.0 + fabs(L->b0))) {
            return 0;
        }
    }
    *t_s = t_star;
    return 1;
}

/* A forward braking downshift (0 < r_A < r_B) along its construction (numeric/regen.py
 * regen_batch, docs/theorems.md "Scenario 3"): the torque phase at gear-A speed over t_tr, the
 * inertia phase at the largest admissible motor torque, a wait at the motor speed limit where
 * it gets there first, gear B at the shift's end (or a later one), max_sync_time. No clutch torque-rate limit:
 * gearsym_shift_case carries none (the Python checks it against the vehicle's dTdt_max). */
static int regen_downshift(const gearsym_shift_case *s, const scenario *sc, long *steps)
{
    const gearsym_constants *c = s->c;
    const gearsym_motor *m = s->motor;
    const double s_A = sign_of(c->k_A), t_tr = s->t_tr, w_max = m->w_max;
    double g[14], w_out1, w1, T_m1, T_B1, w_top, need, t_s, t_end, B[2], w_out_s;
    regen_law L;
    int how;
    if (sc->w_in0 > w_max || over_limit(m, sc->w_in0, sc->T_m0)) {
        return GEARSYM_INFEASIBLE;
    }
    gearsym_cform_transfer_affine(c, g);
    L.d0 = g[GEARSYM_TRANSFER_AFFINE_DW_IN] + g[GEARSYM_TRANSFER_AFFINE_DW_IN_BY_DW_OUT] * sc->a_out
           + g[GEARSYM_TRANSFER_AFFINE_DW_IN_BY_T_O] * sc->T_o;
    L.dw = g[GEARSYM_TRANSFER_AFFINE_DW_IN_BY_W_IN];
    L.dO = g[GEARSYM_TRANSFER_AFFINE_DW_IN_BY_W_OUT];
    L.dT = g[GEARSYM_TRANSFER_AFFINE_DW_IN_BY_T_M];
    L.b0 = g[GEARSYM_TRANSFER_AFFINE_T_B] + g[GEARSYM_TRANSFER_AFFINE_T_B_BY_DW_OUT] * sc->a_out
           + g[GEARSYM_TRANSFER_AFFINE_T_B_BY_T_O] * sc->T_o;
    L.bw = g[GEARSYM_TRANSFER_AFFINE_T_B_BY_W_IN];
    L.bO = g[GEARSYM_TRANSFER_AFFINE_T_B_BY_W_OUT];
    L.bT = g[GEARSYM_TRANSFER_AFFINE_T_B_BY_T_M];
    L.s_B = sign_of(c->k_B);
    L.w_out0 = sc->w_out0;
    L.a_out = sc->a_out;
    L.m = m;
    if (s_A * sc->T_A0 >= 0.0 || !(L.dT > 0.0)) {
        return GEARSYM_NO_VERDICT; /* the inertia phase could come first: not decided here */
    }
    if (!(isfinite(t_tr) && t_tr > 0.0)) {
        return GEARSYM_BAD_INPUT;
    }
    /* (1) the torque phase's end: T_A = 0, w_in = r_A w_out, w_in' = r_A w_out' */
    w_out1 = sc->w_out0 + sc->a_out * t_tr;
    w1 = c->r_A * w_out1;
    T_m1 = (c->r_A * sc->a_out - L.d0 - L.dw * w1 - L.dO * w_out1) / L.dT;
    T_B1 = L.b0 + L.bw * w1 + L.bO * w_out1 + L.bT * T_m1;
    if (L.s_B * T_B1 > GEARSYM_DEMAND_SLACK * (1.0 + fabs(L.b0))) {
        return GEARSYM_INFEASIBLE;
    }
    w_top = c->r_A * (sc->w_out0 > w_out1 ? sc->w_out0 : w_out1);
    need = fabs(sc->T_m0) > fabs(T_m1) ? fabs(sc->T_m0) : fabs(T_m1);
    if (w_top > w_max || over_limit(m, w_top, need)) {
        return GEARSYM_INFEASIBLE;
    }
    /* (2) the inertia phase */
    how = regen_inertia(&L, c->r_B, t_tr, w1, steps, &t_end);
    if (how == GEARSYM_REGEN_SPENT) {
        return GEARSYM_NOT_DECIDED; /* numeric/regen.py's cause "not decided" */
    }
    if (how == GEARSYM_REGEN_NEVER || how == GEARSYM_REGEN_DRIVES) {
        return GEARSYM_INFEASIBLE;
    }
    t_s = t_end;
    if (how == GEARSYM_REGEN_CAP) { /* (3) wait at the speed limit for gear-B speed */
        double ends[2];
        int i;
        if (!(sc->a_out < 0.0)) {
            return GEARSYM_INFEASIBLE;
        }
        t_s = (w_max / c->r_B - sc->w_out0) / sc->a_out;
        ends[0] = t_end;
        ends[1] = t_s;
        for (i = 0; i < 2; ++i) {
            const double w_out = sc->w_out0 + sc->a_out * ends[i];
            const double T_h = -(L.d0 + L.dw * w_max + L.dO * w_out) / L.dT;
            const double T_Bh = L.b0 + L.bw * w_max + L.bO * w_out + L.bT * T_h;
            if (over_limit(m, w_max, T_h) ||
                L.s_B * T_Bh > GEARSYM_DEMAND_SLACK * (1.0 + fabs(L.b0))) {
                return GEARSYM_INFEASIBLE;
            }
        }
    }
    /* (4) gear B at the shift's end; over its limit there, a later end (later_end) */
    w_out_s = sc->w_out0 + sc->a_out * t_s;
    gearsym_cform_stuck_B(c, w_out_s, sc->a_out, sc->T_o, B);
    if (over_limit(m, c->r_B * w_out_s, B[GEARSYM_STUCK_B_T_M])) {
        if (!(sc->a_out < 0.0) || !later_end(s, sc, &L, w1, &t_s)) {
            return GEARSYM_INFEASIBLE;
        }
        w_out_s = sc->w_out0 + sc->a_out * t_s;
        gearsym_cform_stuck_B(c, w_out_s, sc->a_out, sc->T_o, B);
        if (over_limit(m, c->r_B * w_out_s, B[GEARSYM_STUCK_B_T_M])) {
            return GEARSYM_INFEASIBLE;
        }
    }
    if (t_s > GEARSYM_REGEN_HORIZON) { /* a wait beyond the horizon */
        return GEARSYM_INFEASIBLE;
    }
    return t_s > s->max_sync_time ? GEARSYM_INFEASIBLE : GEARSYM_FEASIBLE;
}

static int forward_downshift(const gearsym_constants *c)
{
    return 0.0 < c->r_A && c->r_A < c->r_B;
}

#define GEARSYM_UPSHIFT_INERTIA 0.25 /* s, numeric/regen.py UPSHIFT_INERTIA */

/* When a braking shift other than a forward downshift ends in gear B (numeric/regen.py
 * shift_end): an upshift after its inertia phase and torque phase; 0 otherwise. */
static double regen_shift_end(const gearsym_shift_case *s)
{
    return fabs(s->c->r_A) > fabs(s->c->r_B) ? s->t_tr + GEARSYM_UPSHIFT_INERTIA : 0.0;
}

/* The braking shift of scenario 3 (numeric/regen.py regen_batch): no one-way element with
 * negative torque; a forward downshift along its construction (regen_downshift), any other
 * shift with the motor within its limits in gear A at the start and in gear B at the shift's
 * end (regen_shift_end), which the vehicle reaches before it stops. */
static int regen(const gearsym_shift_case *s, const scenario *sc, long *steps)
{
    const gearsym_constants *c = s->c;
    const gearsym_motor *m = s->motor;
    const double t_end = regen_shift_end(s), w_out = sc->w_out0 + sc->a_out * t_end;
    double B[2], w_B;
    gearsym_cform_stuck_B(c, sc->w_out0, sc->a_out, sc->T_o, B);
    if (((s->one_way & GEARSYM_OFF_GOING_ONE_WAY) && sc->T_A0 < 0.0) ||
        ((s->one_way & GEARSYM_ON_COMING_ONE_WAY) && B[GEARSYM_STUCK_B_T_B] < 0.0)) {
        return GEARSYM_INFEASIBLE;
    }
    if (forward_downshift(c)) {
        return regen_downshift(s, sc, steps);
    }
    if (t_end > 0.0 && ((s->one_way & GEARSYM_OFF_GOING_ONE_WAY) ||
                        (w_out <= 0.0 && sc->a_out < 0.0))) {
        /* an upshift's one-way off-going element would slip the way it locks as the input
         * falls; or the vehicle stops before the shift ends */
        return GEARSYM_INFEASIBLE;
    }
    gearsym_cform_stuck_B(c, w_out, sc->a_out, sc->T_o, B);
    w_B = c->r_B * w_out;
    if (sc->w_in0 > m->w_max || w_B > m->w_max ||
        fabs(sc->T_m0) > sc->avail0 * (1.0 + GEARSYM_DEMAND_SLACK) ||
        fabs(B[GEARSYM_STUCK_B_T_M]) > gearsym_torque_available(m, w_B) *
                                           (1.0 + GEARSYM_DEMAND_SLACK)) {
        return GEARSYM_INFEASIBLE;
    }
    return GEARSYM_FEASIBLE;
}

/* A braking shift (numeric/check.py braking): the off-going element does not carry torque in
 * its driving direction in gear A, sign(k_A) T_A0 <= 0 (the element torques decide, not the
 * sign of the motor torque). */
static int braking(const gearsym_shift_case *s, const scenario *sc)
{
    const double k = s->c->k_A;
    return (k > 0.0 ? sc->T_A0 : (k < 0.0 ? -sc->T_A0 : 0.0)) <= 0.0;
}

/* Gear B carries the demand at the end t_end of the construction (numeric/gear_b.py
 * gear_B_batch): the motor torque gear B stuck needs at w_out(t_end) within its torque and
 * power limits, its speed within n_max. */
static int gear_B_carries(const gearsym_shift_case *s, const scenario *sc, double t_end)
{
    double B[2];
    const double w_out = sc->w_out0 + sc->a_out * t_end, w_B = s->c->r_B * w_out;
    gearsym_cform_stuck_B(s->c, w_out, sc->a_out, sc->T_o, B);
    return w_B <= s->motor->w_max &&
           fabs(B[GEARSYM_STUCK_B_T_M]) <= gearsym_torque_available(s->motor, w_B) *
                                                (1.0 + GEARSYM_DEMAND_SLACK);
}

/* Gear B cannot carry the demand at any end (numeric/gear_b.py never_carries): it fails at
 * the start while the output speeds up and its need only grows with the output speed. */
static int gear_B_never_carries(const gearsym_shift_case *s, const scenario *sc)
{
    double B[2], g[8];
    const double w_B = s->c->r_B * sc->w_out0;
    if (sc->a_out < 0.0 || gear_B_carries(s, sc, 0.0)) {
        return 0;
    }
    if (w_B > s->motor->w_max) {
        return 1;
    }
    gearsym_cform_stuck_B(s->c, sc->w_out0, sc->a_out, sc->T_o, B);
    gearsym_cform_stuck_B_affine(s->c, g);
    return B[GEARSYM_STUCK_B_T_M] > 0.0 && g[GEARSYM_STUCK_B_AFFINE_T_M_BY_W_OUT] >= 0.0;
}

/* The output's direction: w_out0's, at standstill a_out's (numeric/gear_b.py). */
static double output_direction(const scenario *sc)
{
    return sc->w_out0 != 0.0 ? sign_of(sc->w_out0) : sign_of(sc->a_out);
}

/* The input turns backwards in gear A (numeric/check.py input_backwards): r_A times the
 * output's direction (w_out0's, at standstill a_out's) < 0, a reverse gear with the vehicle
 * moving forward; the constructions take a forward-turning input: no verdict. */
static int input_backwards(const gearsym_shift_case *s, const scenario *sc)
{
    return s->c->r_A * output_direction(sc) < 0.0;
}

/* The element the theorem's construction makes carry torque while it slips is a one-way one,
 * which carries none until it locks (Eq:torqueOWC; numeric/check.py friction_needed):
 * Theorem 1's on-coming element, Theorem 3's off-going one. No verdict. */
static int friction_needed(const gearsym_shift_case *s)
{
    return (s->one_way & (s->theorem == GEARSYM_THEOREM_1 ? GEARSYM_ON_COMING_ONE_WAY
                                                          : GEARSYM_OFF_GOING_ONE_WAY)) != 0;
}

/* The verdict of the theorem (motor driving in gear A) with gear B's test at the end of its
 * construction: Theorem 1 after the torque phase (t_tr), Theorem 3 after the torque phase
 * that follows synchronisation (t_s + t_tr); numeric/check.py shift_end. Where a premise of
 * the construction fails (input_backwards, friction_needed) no verdict, which gear B's test
 * makes infeasible only where gear B never carries (check's order). */
static int theorem_verdict(const gearsym_shift_case *s, const scenario *sc, long *steps)
{
    double x, y, t_end;
    int rc;
    if (input_backwards(s, sc) || friction_needed(s)) {
        rc = GEARSYM_NO_VERDICT;
        t_end = 0.0;
    } else if (s->theorem == GEARSYM_THEOREM_1) {
        rc = gearsym_theorem1(s->c, s->motor, sc->w_out0, sc->a_out, sc->T_o, s->t_tr, &x, &y);
        t_end = s->t_tr;
    } else {
        rc = (s->one_way & GEARSYM_ON_COMING_ONE_WAY)
                 ? gearsym_theorem3_one_way_within(s->c, s->motor, sc->w_out0, sc->a_out,
                                                   sc->T_o, steps, &x)
                 : gearsym_theorem3_max_sync_within(s->c, s->motor, sc->w_out0, sc->a_out,
                                                    sc->T_o, s->max_sync_time, steps, &x);
        if (rc == GEARSYM_FEASIBLE && x > s->max_sync_time) {
            return GEARSYM_INFEASIBLE;
        }
        t_end = x + s->t_tr;
    }
    if (rc == GEARSYM_FEASIBLE && !gear_B_carries(s, sc, t_end)) {
        return GEARSYM_INFEASIBLE;
    }
    if ((rc == GEARSYM_NO_VERDICT || rc == GEARSYM_NOT_APPLICABLE || rc == GEARSYM_NOT_DECIDED) &&
        gear_B_never_carries(s, sc)) {
        return GEARSYM_INFEASIBLE;
    }
    return rc;
}

/* Which gear of the shift cannot be held with the output turning (numeric/gear_b.py
 * one_way_locks): the other gear's element, a one-way one, open in it, would slip the way it
 * cannot (Eq:torqueOWC: slip > 0), its slip k (w_in - r w_out) at w_in = r_gear w_out; the
 * output's direction is w_out0's, at standstill a_out's. */
static int one_way_locks(const gearsym_shift_case *s, const scenario *sc)
{
    const gearsym_constants *c = s->c;
    const double turning = output_direction(sc);
    if ((s->one_way & GEARSYM_ON_COMING_ONE_WAY) && c->k_B * (c->r_A - c->r_B) * turning > 0.0) {
        return GEARSYM_BLOCKED_ONE_WAY_LOCKS_IN_A;
    }
    if ((s->one_way & GEARSYM_OFF_GOING_ONE_WAY) && c->k_A * (c->r_B - c->r_A) * turning > 0.0) {
        return GEARSYM_BLOCKED_ONE_WAY_LOCKS_IN_B;
    }
    /* a one-way element of neither gear (<name>_idle_one_way_of, numeric/one_way_idle.py) */
    if (((s->one_way & GEARSYM_IDLE_ONE_WAY_LOCKS_FORWARD) && turning > 0.0) ||
        ((s->one_way & GEARSYM_IDLE_ONE_WAY_LOCKS_BACKWARD) && turning < 0.0)) {
        return GEARSYM_BLOCKED_IDLE_ONE_WAY_LOCKS;
    }
    return GEARSYM_BLOCKED_NONE;
}

/* check's overrides before the shift, in its order (numeric/check.py blocked_by): a gear
 * whose other one-way element would lock, over speed in gear A, a demand over 100 %. */
static int blocked_by(const gearsym_shift_case *s, const scenario *sc)
{
    const int locks = one_way_locks(s, sc);
    if (locks != GEARSYM_BLOCKED_NONE) {
        return locks;
    }
    if (sc->w_in0 > s->motor->w_max) {
        return GEARSYM_BLOCKED_MOTOR_SPEED;
    }
    return fabs(sc->dtd) > 1.0 + GEARSYM_DEMAND_SLACK ? GEARSYM_BLOCKED_DEMAND
                                                      : GEARSYM_BLOCKED_NONE;
}

static int blocked(const gearsym_shift_case *s, const scenario *sc)
{
    return blocked_by(s, sc) != GEARSYM_BLOCKED_NONE;
}

static int in_range(double x, double lo, double hi)
{
    return x >= lo && x <= hi; /* false for NAN */
}

/* The vehicle's ranges (docs/input-limits.md, the vehicle file's). */
static int valid_vehicle(const gearsym_vehicle *veh)
{
    return veh != NULL && in_range(veh->m, 1.0, 1e6) && in_range(veh->r_w, 0.01, 5.0) &&
           in_range(veh->A_f, 0.0, 100.0) && in_range(veh->C_d, 0.0, 5.0) &&
           in_range(veh->C_r, 0.0, 1.0) && in_range(veh->rho, 0.0, 10.0) &&
           in_range(veh->g, 0.0, 100.0) && in_range(veh->alpha, -1.5, 1.5);
}

static int valid_case(const gearsym_shift_case *s)
{
    return s != NULL && gearsym_constants_valid(s->c) && gearsym_motor_valid(s->motor) &&
           valid_vehicle(s->veh) &&
           (s->theorem == GEARSYM_THEOREM_1 || s->theorem == GEARSYM_THEOREM_3) &&
           s->one_way >= 0 &&
           s->one_way <= (GEARSYM_OFF_GOING_ONE_WAY | GEARSYM_ON_COMING_ONE_WAY |
                          GEARSYM_IDLE_ONE_WAY_LOCKS_FORWARD | GEARSYM_IDLE_ONE_WAY_LOCKS_BACKWARD) &&
           in_range(s->t_tr, 1e-4, 60.0) &&
           (in_range(s->max_sync_time, 1e-4, 3600.0) || s->max_sync_time == INFINITY);
}

/* Absurd (though valid) inputs can overflow the scenario: no verdict then. */
static int finite_scenario(const scenario *sc)
{
    return isfinite(sc->T_m0) && isfinite(sc->T_o) && isfinite(sc->T_A0) && isfinite(sc->dtd);
}

/* The verdict before check's overrides: the braking shift's (no verdict where the input
 * turns backwards, numeric/check.py) or the theorem's. */
static int decide(const gearsym_shift_case *s, const scenario *sc, long *steps)
{
    if (!braking(s, sc)) {
        return theorem_verdict(s, sc, steps);
    }
    return input_backwards(s, sc) ? GEARSYM_NO_VERDICT : regen(s, sc, steps);
}

/* gearsym_shift_verdict on a valid case at a valid point, its integrations within *steps. */
static int verdict(const gearsym_shift_case *s, double v, double a_r, long *steps)
{
    scenario sc;
    int rc;
    scenario_of(s, v, a_r, &sc);
    if (!finite_scenario(&sc)) {
        return GEARSYM_BAD_INPUT;
    }
    rc = decide(s, &sc, steps);
    if (rc != GEARSYM_BAD_INPUT && blocked(s, &sc)) {
        return GEARSYM_INFEASIBLE;
    }
    return rc;
}

int gearsym_shift_verdict(const gearsym_shift_case *s, double v, double a_r)
{
    long steps = GEARSYM_MAX_STEPS;
    if (!valid_case(s) || !in_range(v, 0.0, GEARSYM_MAX_SPEED) ||
        !in_range(a_r, -GEARSYM_MAX_ACCEL, GEARSYM_MAX_ACCEL)) {
        return GEARSYM_BAD_INPUT;
    }
    return verdict(s, v, a_r, &steps);
}

int gearsym_shift_blocked_by(const gearsym_shift_case *s, double v, double a_r)
{
    scenario sc;
    if (!valid_case(s) || !in_range(v, 0.0, GEARSYM_MAX_SPEED) ||
        !in_range(a_r, -GEARSYM_MAX_ACCEL, GEARSYM_MAX_ACCEL)) {
        return GEARSYM_BAD_INPUT;
    }
    scenario_of(s, v, a_r, &sc);
    return finite_scenario(&sc) ? blocked_by(s, &sc) : GEARSYM_BAD_INPUT;
}

double gearsym_demand_of_accel(const gearsym_constants *c, const gearsym_motor *m,
                               const gearsym_vehicle *veh, double v, double a_r)
{
    gearsym_shift_case s;
    scenario sc;
    if (!gearsym_constants_valid(c) || !gearsym_motor_valid(m) || !valid_vehicle(veh) ||
        !in_range(v, 0.0, GEARSYM_MAX_SPEED) ||
        !in_range(a_r, -GEARSYM_MAX_ACCEL, GEARSYM_MAX_ACCEL)) {
        return NAN;
    }
    s.c = c;
    s.motor = m;
    s.veh = veh;
    scenario_of(&s, v, a_r, &sc);
    return sc.dtd;
}

/* The motor torque in gear A, T_m0(a) = s0 + s1 a, from the exact gains. */
static void demand_line(const gearsym_constants *c, const gearsym_vehicle *veh, double v,
                        double *s0, double *s1)
{
    double g[8], T[2];
    const double w_out0 = c->F * v / veh->r_w;
    gearsym_cform_stuck_A_affine(c, g);
    gearsym_vehicle_output_torque_affine(veh, v, T);
    *s0 = g[GEARSYM_STUCK_A_AFFINE_T_M] + g[GEARSYM_STUCK_A_AFFINE_T_M_BY_W_OUT] * w_out0
          + g[GEARSYM_STUCK_A_AFFINE_T_M_BY_T_O] * T[GEARSYM_VEHICLE_OUTPUT_TORQUE_AFFINE_T_O];
    *s1 = g[GEARSYM_STUCK_A_AFFINE_T_M_BY_DW_OUT] * c->F / veh->r_w
          + g[GEARSYM_STUCK_A_AFFINE_T_M_BY_T_O]
                * T[GEARSYM_VEHICLE_OUTPUT_TORQUE_AFFINE_T_O_BY_A_R];
}

double gearsym_accel_of_demand(const gearsym_constants *c, const gearsym_motor *m,
                               const gearsym_vehicle *veh, double v, double dtd)
{
    double s0, s1, avail;
    if (!gearsym_constants_valid(c) || !gearsym_motor_valid(m) || !valid_vehicle(veh) ||
        !in_range(v, 0.0, GEARSYM_MAX_SPEED) || !in_range(dtd, -GEARSYM_MAX_DTD, GEARSYM_MAX_DTD)) {
        return NAN;
    }
    avail = gearsym_torque_available(m, c->r_A * c->F * v / veh->r_w);
    demand_line(c, veh, v, &s0, &s1);
    return s1 != 0.0 ? (dtd * avail - s0) / s1 : NAN;
}

/* ---------------------------------------------------------------- breakpoints */
typedef struct {
    double x[GEARSYM_MAX_BREAKS];
    int n;
    double lo, hi;
} breaks;

/* A root within GEARSYM_EDGE (relative) of an end of the range is that end, to rounding: it
 * splits off no interval (numeric/boundary.py does the same). */
static void add_break(breaks *b, double x)
{
    const double eps = GEARSYM_EDGE * (1.0 + fabs(b->lo) + fabs(b->hi));
    if (x - b->lo > eps && b->hi - x > eps && b->n < GEARSYM_MAX_BREAKS) {
        b->x[b->n++] = x;
    }
}

/* Where q0 + q1 a = target. */
static void add_linear(breaks *b, double q0, double q1, double target)
{
    if (q1 != 0.0 && isfinite(target)) {
        add_break(b, (target - q0) / q1);
    }
}

/* Where A a^2 + B a + C = 0 (the larger root first, no cancellation). */
static void add_quadratic(breaks *b, double A, double B, double C)
{
    double disc, q;
    if (A == 0.0) {
        add_linear(b, C, B, 0.0);
        return;
    }
    disc = B * B - 4.0 * A * C;
    if (!(disc >= 0.0)) {
        return;
    }
    q = -0.5 * (B + (B >= 0.0 ? sqrt(disc) : -sqrt(disc)));
    add_break(b, q / A);
    if (q != 0.0) {
        add_break(b, C / q);
    }
}

/* An output of a C-form function affine in (w_out, dw_out, T_o) along w_out = w0 + w1 a,
 * dw_out = k a, T_o = T0 + T1 a: offset and gain in a. g[i], g[iw], g[id], g[iT]: the output
 * and its gains (the generated GEARSYM_*_AFFINE_* indices). */
static void along(const double *g, int i, int iw, int id, int iT, double w0, double w1,
                  double k, double T0, double T1, double *q0, double *q1)
{
    *q0 = g[i] + g[iw] * w0 + g[iT] * T0;
    *q1 = g[iw] * w1 + g[id] * k + g[iT] * T1;
}

/* Where gear B's criteria at the end t_end of a shift change sign along the acceleration a
 * (w_out = w0 + k t_end a): its torque, power (|T_m| w = P_max) and speed. gB: the
 * stuck_B_affine gains, T: the output torque's affine form in a. */
static void gear_B_breaks(const gearsym_shift_case *s, breaks *b, const double *gB,
                          const double *T, double w0, double k, double t_end)
{
    const gearsym_motor *m = s->motor;
    const double p0 = s->c->r_B * w0, p1 = s->c->r_B * k * t_end;
    double q0, q1;
    along(gB, GEARSYM_STUCK_B_AFFINE_T_M, GEARSYM_STUCK_B_AFFINE_T_M_BY_W_OUT,
          GEARSYM_STUCK_B_AFFINE_T_M_BY_DW_OUT, GEARSYM_STUCK_B_AFFINE_T_M_BY_T_O, w0,
          k * t_end, k, T[GEARSYM_VEHICLE_OUTPUT_TORQUE_AFFINE_T_O],
          T[GEARSYM_VEHICLE_OUTPUT_TORQUE_AFFINE_T_O_BY_A_R], &q0, &q1);
    add_linear(b, q0, q1, m->T_max);
    add_linear(b, q0, q1, -m->T_max);
    add_linear(b, p0, p1, m->w_max);
    add_linear(b, p0, p1, 0.0);
    if (isfinite(m->P_max)) {
        add_quadratic(b, p1 * q1, p0 * q1 + p1 * q0, p0 * q0 - m->P_max);
        add_quadratic(b, p1 * q1, p0 * q1 + p1 * q0, p0 * q0 + m->P_max);
    }
}

/* Every acceleration in (lo, hi) where one of the closed-form criteria of the verdict changes
 * sign: the off-going torque (regen), the demand at +-100 %, the braking shift's torques and
 * limits, (Theorem 1) the end of the torque phase's torque, speed and power and gear B's
 * at that end, and at standstill a = 0 (the output's direction: one_way_locks,
 * input_backwards). Between two of them the verdict is constant but for Theorem 3's
 * synchronisation. */
static void breakpoints(const gearsym_shift_case *s, double v, breaks *b)
{
    const gearsym_constants *c = s->c;
    const gearsym_motor *m = s->motor;
    const double k = c->F / s->veh->r_w, w0 = k * v, sl = 1.0 + GEARSYM_DEMAND_SLACK;
    const double availA = gearsym_torque_available(m, c->r_A * w0);
    const double availB = gearsym_torque_available(m, c->r_B * w0);
    double gA[8], gB[8], T[2], q0, q1;
    gearsym_cform_stuck_A_affine(c, gA);
    gearsym_cform_stuck_B_affine(c, gB);
    gearsym_vehicle_output_torque_affine(s->veh, v, T);
#define GEARSYM_ALONG(g, F, w1)                                                               \
    along(g, F, F##_BY_W_OUT, F##_BY_DW_OUT, F##_BY_T_O, w0, w1, k,                            \
          T[GEARSYM_VEHICLE_OUTPUT_TORQUE_AFFINE_T_O],                                         \
          T[GEARSYM_VEHICLE_OUTPUT_TORQUE_AFFINE_T_O_BY_A_R], &q0, &q1)
    GEARSYM_ALONG(gA, GEARSYM_STUCK_A_AFFINE_T_M, 0.0);
    add_linear(b, q0, q1, 0.0);
    add_linear(b, q0, q1, sl * availA);
    add_linear(b, q0, q1, -sl * availA);
    GEARSYM_ALONG(gA, GEARSYM_STUCK_A_AFFINE_T_A, 0.0);
    add_linear(b, q0, q1, 0.0);
    GEARSYM_ALONG(gB, GEARSYM_STUCK_B_AFFINE_T_M, 0.0);
    add_linear(b, q0, q1, sl * availB);
    add_linear(b, q0, q1, -sl * availB);
    GEARSYM_ALONG(gB, GEARSYM_STUCK_B_AFFINE_T_B, 0.0);
    add_linear(b, q0, q1, 0.0);
    if (s->theorem == GEARSYM_THEOREM_1) {
        /* end of the torque phase: w_out = w_out0 + a_out t_tr, w_in = r_A w_out */
        double g1[8], p0, p1;
        gearsym_cform_theorem1_affine(c, g1);
        GEARSYM_ALONG(g1, GEARSYM_THEOREM1_AFFINE_T_M, k * s->t_tr);
        p0 = c->r_A * w0;
        p1 = c->r_A * k * s->t_tr;
        add_linear(b, q0, q1, m->T_max);
        add_linear(b, p0, p1, m->w_max);
        add_linear(b, p0, p1, 0.0);
        if (isfinite(m->P_max)) { /* P_m = w_in T_m = P_max */
            add_quadratic(b, p1 * q1, p0 * q1 + p1 * q0, p0 * q0 - m->P_max);
        }
        /* gear B at the end of the shift (t_tr) */
        gear_B_breaks(s, b, gB, T, w0, k, s->t_tr);
    }
    if (v == 0.0) { /* at standstill the output turns the way a does (locks, input_backwards) */
        add_break(b, 0.0);
    }
    if (regen_shift_end(s) > 0.0) { /* a braking upshift: gear B at its end, the stop */
        gear_B_breaks(s, b, gB, T, w0, k, regen_shift_end(s));
        add_linear(b, w0, k * regen_shift_end(s), 0.0);
    }
#undef GEARSYM_ALONG
}

static void sort(double *x, int n)
{
    int i, j;
    for (i = 1; i < n; ++i) {
        const double key = x[i];
        for (j = i - 1; j >= 0 && x[j] > key; --j) {
            x[j + 1] = x[j];
        }
        x[j + 1] = key;
    }
}

/* check's verdict at a scanned point is feasible (1) or not (0), within the search's steps;
 * -1 where those ran out (the search is not decided). */
static int feasible_at(const gearsym_shift_case *s, double v, double a, long *steps)
{
    const int rc = verdict(s, v, a, steps);
    GEARSYM_COUNT();
    if (rc == GEARSYM_NOT_DECIDED && *steps <= 0) {
        return -1;
    }
    return rc == GEARSYM_FEASIBLE;
}

/* The extreme feasible acceleration in [lo, hi] towards dir (+1 largest, -1 smallest), every
 * integration within GEARSYM_SEARCH_MAX_STEPS steps in all. */
static int search(const gearsym_shift_case *s, double v, double lo, double hi, double tol,
                  int dir, double *out)
{
    breaks b;
    int i, f;
    long steps = GEARSYM_SEARCH_MAX_STEPS;
    const double end = dir > 0 ? hi : lo;
    if (out == NULL) {
        return GEARSYM_BAD_INPUT;
    }
    *out = NAN;
    if (!valid_case(s) || !in_range(v, 0.0, GEARSYM_MAX_SPEED) ||
        !in_range(lo, -GEARSYM_MAX_ACCEL, GEARSYM_MAX_ACCEL) ||
        !in_range(hi, -GEARSYM_MAX_ACCEL, GEARSYM_MAX_ACCEL) || lo > hi || !(tol > 0.0) ||
        !isfinite(tol)) {
        return GEARSYM_BAD_INPUT;
    }
    i = verdict(s, v, end, &steps);
    if (i == GEARSYM_BAD_INPUT) {
        return GEARSYM_BAD_INPUT;
    }
    if (i == GEARSYM_FEASIBLE) {
        *out = end;
        return GEARSYM_BOUNDARY_AT_END;
    }
    b.n = 0;
    b.lo = lo;
    b.hi = hi;
    b.x[b.n++] = lo;
    b.x[b.n++] = hi;
    breakpoints(s, v, &b);
    sort(b.x, b.n);
    for (i = 0; i + 1 < b.n; ++i) {
        /* intervals from the searched end inwards: x_out nearer to it */
        const int k = dir > 0 ? b.n - 2 - i : i;
        const double x_out = dir > 0 ? b.x[k + 1] : b.x[k], x_in = dir > 0 ? b.x[k] : b.x[k + 1];
        const double mid = 0.5 * (x_in + x_out);
        scenario sc;
        if (!(x_in != x_out)) {
            continue;
        }
        scenario_of(s, v, mid, &sc);
        if (blocked(s, &sc)) {
            continue;
        }
        if ((braking(s, &sc) && !forward_downshift(s->c)) ||
            (!braking(s, &sc) && s->theorem == GEARSYM_THEOREM_1)) { /* closed form: constant */
            GEARSYM_COUNT();
            if (decide(s, &sc, &steps) == GEARSYM_FEASIBLE) {
                *out = x_out;
                return GEARSYM_BOUNDARY_FOUND;
            }
            continue;
        }
        /* Theorem 3: scan from x_out inwards, bisect the first transition (bracketed) */
        f = feasible_at(s, v, x_out, &steps);
        if (f < 0) {
            return GEARSYM_NOT_DECIDED;
        }
        if (f) {
            *out = x_out;
            return GEARSYM_BOUNDARY_FOUND;
        } else {
            double bad = x_out;
            int j;
            for (j = 1; j <= GEARSYM_SCAN; ++j) {
                const double x = j == GEARSYM_SCAN ? x_in
                                                   : x_out + (x_in - x_out) * j / GEARSYM_SCAN;
                f = feasible_at(s, v, x, &steps);
                if (f < 0) {
                    return GEARSYM_NOT_DECIDED;
                }
                if (f) {
                    double good = x;
                    int n;
                    for (n = 0; n < GEARSYM_BISECTIONS && fabs(bad - good) > tol; ++n) {
                        const double m = 0.5 * (bad + good);
                        if (m == bad || m == good) {
                            break;
                        }
                        f = feasible_at(s, v, m, &steps);
                        if (f < 0) {
                            return GEARSYM_NOT_DECIDED;
                        }
                        if (f) {
                            good = m;
                        } else {
                            bad = m;
                        }
                    }
                    *out = good;
                    return GEARSYM_BOUNDARY_FOUND;
                }
                bad = x;
            }
        }
    }
    return GEARSYM_BOUNDARY_NONE;
}

int gearsym_max_accel(const gearsym_shift_case *s, double v, double a_lo, double a_hi,
                      double tol, double *a)
{
    return search(s, v, a_lo, a_hi, tol, 1, a);
}

int gearsym_min_accel(const gearsym_shift_case *s, double v, double a_lo, double a_hi,
                      double tol, double *a)
{
    return search(s, v, a_lo, a_hi, tol, -1, a);
}

/* The demand axis: the demand is affine in the acceleration, T_m0(a) / T_avail(w_in0); a
 * demand range is an acceleration range, reversed where the demand falls with it. */
static int demand_search(const gearsym_shift_case *s, double v, double d_lo, double d_hi,
                         double tol, int dir, double *out)
{
    double s0, s1, avail, slope, a_lo, a_hi, a;
    int rc;
    if (out == NULL) {
        return GEARSYM_BAD_INPUT;
    }
    *out = NAN;
    if (!valid_case(s) || !in_range(v, 0.0, GEARSYM_MAX_SPEED) ||
        !in_range(d_lo, -GEARSYM_MAX_DTD, GEARSYM_MAX_DTD) ||
        !in_range(d_hi, -GEARSYM_MAX_DTD, GEARSYM_MAX_DTD) || d_lo > d_hi || !(tol > 0.0) ||
        !isfinite(tol)) {
        return GEARSYM_BAD_INPUT;
    }
    demand_line(s->c, s->veh, v, &s0, &s1);
    avail = gearsym_torque_available(s->motor, s->c->r_A * s->c->F * v / s->veh->r_w);
    slope = s1 / avail; /* d dtd / d a */
    if (!(slope != 0.0) || !isfinite(slope)) {
        return GEARSYM_BAD_INPUT;
    }
    a_lo = gearsym_accel_of_demand(s->c, s->motor, s->veh, v, slope > 0.0 ? d_lo : d_hi);
    a_hi = gearsym_accel_of_demand(s->c, s->motor, s->veh, v, slope > 0.0 ? d_hi : d_lo);
    if (a_lo > a_hi) { /* rounding of a one-point range */
        a_lo = a_hi;
    }
    rc = search(s, v, a_lo, a_hi, tol / fabs(slope), slope > 0.0 ? dir : -dir, &a);
    if (rc == GEARSYM_BOUNDARY_AT_END) {
        *out = dir > 0 ? d_hi : d_lo;
    } else if (rc == GEARSYM_BOUNDARY_FOUND) {
        /* the demand at the acceleration found, kept inside [d_lo, d_hi] where rounding of the
         * range's ends (or of a one-point range) would put it just outside */
        const double d = gearsym_demand_of_accel(s->c, s->motor, s->veh, v, a);
        if (!isfinite(d)) {
            return GEARSYM_BAD_INPUT;
        }
        *out = d < d_lo ? d_lo : (d > d_hi ? d_hi : d);
    }
    return rc;
}

int gearsym_max_dtd(const gearsym_shift_case *s, double v, double d_lo, double d_hi,
                    double tol, double *dtd)
{
    return demand_search(s, v, d_lo, d_hi, tol, 1, dtd);
}

int gearsym_min_dtd(const gearsym_shift_case *s, double v, double d_lo, double d_hi,
                    double tol, double *dtd)
{
    return demand_search(s, v, d_lo, d_hi, tol, -1, dtd);
}
