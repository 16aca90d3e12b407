#include <math.h>
#include <stddef.h>

#include "gearsym_boundary.h"

#define GEARSYM_DEMAND_SLACK 1e-9 /* check: a demand over 1 + 1e-9 is over 100 % */
#define GEARSYM_SCAN 64           /* Theorem 3: samples per interval of the scan */
#define GEARSYM_MAX_BREAKS 24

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

/* The braking shift of scenario 3 (numeric/regen.py regen_batch): no one-way element with
 * negative torque, the motor within its limits in gear A and in gear B at the start speed. */
static int regen(const gearsym_shift_case *s, const scenario *sc)
{
    const gearsym_constants *c = s->c;
    const gearsym_motor *m = s->motor;
    double B[2], w_B;
    gearsym_cform_stuck_B(c, sc->w_out0, sc->a_out, sc->T_o, B);
    if (((s->one_way & GEARSYM_OFF_GOING_ONE_WAY) && sc->T_A0 < 0.0) ||
        ((s->one_way & GEARSYM_ON_COMING_ONE_WAY) && B[GEARSYM_STUCK_B_T_B] < 0.0)) {
        return GEARSYM_INFEASIBLE;
    }
    w_B = c->r_B * sc->w_out0;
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

/* The verdict of the theorem alone (motor driving in gear A). */
static int theorem_verdict(const gearsym_shift_case *s, const scenario *sc)
{
    double x, y;
    int rc;
    if (s->theorem == GEARSYM_THEOREM_1) {
        return gearsym_theorem1(s->c, s->motor, sc->w_out0, sc->a_out, sc->T_o, s->t_tr, &x, &y);
    }
    rc = gearsym_theorem3(s->c, s->motor, sc->w_out0, sc->a_out, sc->T_o, &x);
    return (rc == GEARSYM_FEASIBLE && x > s->max_sync_time) ? GEARSYM_INFEASIBLE : rc;
}

/* check's overrides before the shift: over speed in gear A, a demand over 100 %. */
static int blocked(const gearsym_shift_case *s, const scenario *sc)
{
    return sc->w_in0 > s->motor->w_max || fabs(sc->dtd) > 1.0 + GEARSYM_DEMAND_SLACK;
}

static int valid_case(const gearsym_shift_case *s)
{
    return s != NULL && s->c != NULL && s->motor != NULL && s->veh != NULL &&
           (s->theorem == GEARSYM_THEOREM_1 || s->theorem == GEARSYM_THEOREM_3) &&
           !isnan(s->max_sync_time) && (s->theorem != GEARSYM_THEOREM_1 ||
                                        (isfinite(s->t_tr) && s->t_tr > 0.0));
}

int gearsym_shift_verdict(const gearsym_shift_case *s, double v, double a_r)
{
    scenario sc;
    int rc;
    if (!valid_case(s) || !isfinite(v) || !isfinite(a_r)) {
        return GEARSYM_BAD_INPUT;
    }
    scenario_of(s, v, a_r, &sc);
    if (!isfinite(sc.T_m0) || !isfinite(sc.T_o)) {
        return GEARSYM_BAD_INPUT;
    }
    rc = braking(s, &sc) ? regen(s, &sc) : theorem_verdict(s, &sc);
    if (rc != GEARSYM_BAD_INPUT && blocked(s, &sc)) {
        return GEARSYM_INFEASIBLE;
    }
    return rc;
}

double gearsym_demand_of_accel(const gearsym_constants *c, const gearsym_motor *m,
                               const gearsym_vehicle *veh, double v, double a_r)
{
    gearsym_shift_case s;
    scenario sc;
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
    double s0, s1;
    const double avail = gearsym_torque_available(m, c->r_A * c->F * v / veh->r_w);
    demand_line(c, veh, v, &s0, &s1);
    return s1 != 0.0 ? (dtd * avail - s0) / s1 : NAN;
}

/* ---------------------------------------------------------------- breakpoints */
typedef struct {
    double x[GEARSYM_MAX_BREAKS];
    int n;
    double lo, hi;
} breaks;

static void add_break(breaks *b, double x)
{
    if (x > b->lo && x < b->hi && b->n < GEARSYM_MAX_BREAKS) {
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

/* Every acceleration in (lo, hi) where one of the closed-form criteria of the verdict changes
 * sign: the off-going torque (regen), the demand at +-100 %, the braking shift's torques and
 * limits, and (Theorem 1) the end of the torque phase's torque, speed and power. Between two
 * of them the verdict is constant but for Theorem 3's synchronisation. */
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

/* Theorem 3's own verdict at a (the closed-form criteria constant around it). */
static int synchronises(const gearsym_shift_case *s, double v, double a)
{
    scenario sc;
    scenario_of(s, v, a, &sc);
    return theorem_verdict(s, &sc) == GEARSYM_FEASIBLE;
}

/* The extreme feasible acceleration in [lo, hi] towards dir (+1 largest, -1 smallest). */
static int search(const gearsym_shift_case *s, double v, double lo, double hi, double tol,
                  int dir, double *out)
{
    breaks b;
    int i;
    const double end = dir > 0 ? hi : lo;
    *out = NAN;
    if (!valid_case(s) || !isfinite(v) || !isfinite(lo) || !isfinite(hi) || lo > hi ||
        !(tol > 0.0)) {
        return GEARSYM_BAD_INPUT;
    }
    i = gearsym_shift_verdict(s, v, end);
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
        if (braking(s, &sc) || s->theorem == GEARSYM_THEOREM_1) { /* closed form: constant */
            if ((braking(s, &sc) ? regen(s, &sc) : theorem_verdict(s, &sc)) == GEARSYM_FEASIBLE) {
                *out = x_out;
                return GEARSYM_BOUNDARY_FOUND;
            }
            continue;
        }
        /* Theorem 3: scan from x_out inwards, bisect the first transition (bracketed) */
        if (synchronises(s, v, x_out)) {
            *out = x_out;
            return GEARSYM_BOUNDARY_FOUND;
        } else {
            double bad = x_out;
            int j;
            for (j = 1; j <= GEARSYM_SCAN; ++j) {
                const double x = j == GEARSYM_SCAN ? x_in
                                                   : x_out + (x_in - x_out) * j / GEARSYM_SCAN;
                if (synchronises(s, v, x)) {
                    double good = x;
                    while (fabs(bad - good) > tol) {
                        const double m = 0.5 * (bad + good);
                        if (m == bad || m == good) {
                            break;
                        }
                        if (synchronises(s, v, m)) {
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
    *out = NAN;
    if (!valid_case(s) || !isfinite(v) || !isfinite(d_lo) || !isfinite(d_hi) || d_lo > d_hi ||
        !(tol > 0.0)) {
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
        *out = gearsym_demand_of_accel(s->c, s->motor, s->veh, v, a);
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
