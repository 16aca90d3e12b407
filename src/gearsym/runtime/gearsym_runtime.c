#include <math.h>
#include <stddef.h>

#include "gearsym_runtime.h"

#define GEARSYM_E 2.718281828459045
#define GEARSYM_NEAR 1e3 /* |a/b| beyond which the root near the c1 = 0 one is guessed */
#define GEARSYM_SMALL 1e-2 /* |x| below which phi1, phi2 are Taylor polynomials; k t below
                              which sync_time takes the second-order expansion */
#define GEARSYM_HELD_MAX_STEP 0.01 /* s, largest step of the held-torque inertia phase */
#define GEARSYM_HELD_RTOL 1e-10 /* its tolerances (numeric/theorem3.py HELD_RTOL, _ATOL) */
#define GEARSYM_HELD_ATOL 1e-9
#define GEARSYM_HELD_HORIZON 60.0 /* s, beyond which the input never synchronises */
#define GEARSYM_HOLD_MARGIN 1e-6  /* slowing output: the input held at n_max (1 - this) */

#ifdef GEARSYM_COUNT_ITERATIONS
unsigned long gearsym_iterations = 0;
#endif

static int in_range(double x, double lo, double hi)
{
    return x >= lo && x <= hi; /* false for NAN */
}

static int constants_bounded(const gearsym_constants *c)
{
    const double x[19] = {c->C1, c->C2, c->C3, c->C4, c->C5, c->C6, c->C7, c->C8, c->I_in,
                          c->I_out, c->d11, c->d12, c->d21, c->d22, c->F, c->r_A, c->r_B,
                          c->k_A, c->k_B};
    int i;
    for (i = 0; i < 19; ++i) {
        if (!in_range(x[i], -GEARSYM_MAX_CONSTANT, GEARSYM_MAX_CONSTANT)) {
            return 0;
        }
    }
    return 1;
}

int gearsym_constants_valid(const gearsym_constants *c)
{
    double a, b, d;
    if (c == NULL || !constants_bounded(c)) {
        return 0;
    }
    if (!(c->I_in > 0.0 && c->I_out > 0.0)) {
        return 0;
    }
    a = c->C1 / c->I_in;
    b = c->C2 / c->I_in;
    d = c->C6 / c->I_out;
    if (!(a > 0.0 && a * d - b * b > 0.0)) {
        return 0;
    }
    if (!(c->d11 >= 0.0 && c->d22 >= 0.0 &&
          c->d11 * c->d22 - c->d12 * c->d12 >= -1e-12 * (c->d11 * c->d22 + c->d12 * c->d12))) {
        return 0;
    }
    return c->F > 0.0 && c->r_A != 0.0 && c->r_B != 0.0;
}

int gearsym_motor_valid(const gearsym_motor *m)
{
    return m != NULL && (in_range(m->P_max, 1.0, 1e8) || m->P_max == INFINITY) &&
           in_range(m->T_max, 0.01, 1e6) && (in_range(m->w_max, 0.1, 1.1e5) || m->w_max == INFINITY);
}

/* The scenario's ranges (gearsym_runtime.h). */
static int scenario_valid(double w_out0, double a_out, double T_o)
{
    return in_range(w_out0, -1e7, 1e7) && in_range(a_out, -1e7, 1e7) && in_range(T_o, -1e10, 1e10);
}

double gearsym_torque_available(const gearsym_motor *m, double w)
{
    double by_power;
    if (isnan(w) || !gearsym_motor_valid(m)) {
        return NAN;
    }
    by_power = w > 0.0 ? m->P_max / w : m->T_max;
    return by_power < m->T_max ? by_power : m->T_max;
}

/* A starting value for u = W(z), z = +-exp(L), on branch -1 where lower (else 0), from
 * L = log|z| so that neither a huge nor a tiny z overflows; within a few per cent. */
static double w_guess(double L, int negative, int lower)
{
    if (!negative) {
        double x, l1;
        if (L > 30.0) {
            return L - log(L) + log(L) / L;
        }
        x = exp(L);
        l1 = log1p(x);
        return l1 * (1.0 - log1p(l1) / (2.0 + l1));
    } else {
        const double z = -exp(L);
        const double r = 2.0 * (1.0 + GEARSYM_E * z);
        const double p = (lower ? -1.0 : 1.0) * sqrt(r > 0.0 ? r : 0.0);
        const double series = -1.0 + p * (1.0 + p * (-1.0 / 3.0 + p * (11.0 / 72.0
                                                                        - p * 43.0 / 540.0)));
        if (!lower) {
            return z < -0.32 ? series
                             : z * (1.0 + 4.0 / 3.0 * z) / (1.0 + z * (7.0 / 3.0 + 5.0 / 6.0 * z));
        }
        if (L > -1.3862943611198906) {
            return series;
        } else {
            const double l2 = log(-L);
            return L - l2 + l2 / L + l2 * (l2 - 2.0) / (2.0 * L * L);
        }
    }
}

/* Halley steps on g(x) = x + log|alpha + beta x| - cst (concave; its roots are Lambert W's,
 * shifted): u + log|u| = log|z| with alpha = 0, beta = 1. */
static double halley(double x, double alpha, double beta, double cst, int steps)
{
    int i;
    for (i = 0; i < steps; ++i) {
        const double v = alpha + beta * x;
        GEARSYM_COUNT();
        const double r = beta / v;
        const double g = x + log(fabs(v)) - cst;
        const double d1 = 1.0 + r;
        const double den = 2.0 * d1 * d1 + g * r * r;
        const double step = den != 0.0 ? 2.0 * g * d1 / den : 0.0;
        if (!isfinite(step)) {
            break;
        }
        x -= step;
        if (fabs(step) <= 1e-16 * fabs(x)) {
            break;
        }
    }
    return x;
}

double gearsym_lambert_w(double z, int branch)
{
    const double e_inv = 0.36787944117144233;
    double L;
    if (isnan(z) || z < -e_inv || (branch != 0 && branch != -1) || (branch == -1 && z >= 0.0)) {
        return NAN;
    }
    if (z == 0.0) {
        return 0.0;
    }
    if (z == -e_inv) {
        return -1.0;
    }
    if (isinf(z)) {
        return INFINITY;
    }
    L = log(fabs(z));
    return halley(w_guess(L, z < 0.0, branch == -1), 0.0, 1.0, L, 4);
}

double gearsym_lambert_time(double c0, double c1, double c2, double k)
{
    /* s = k t, a + b s + c exp(-s) = 0: see gearsym.runtime.lambert_time. */
    const double a = c0, b = c1 / k, c = c2;
    double q, L, s, x;
    int negative, lower;
    if (!(k > 0.0) || !isfinite(k) || !isfinite(c0) || !isfinite(c1) || !isfinite(c2) ||
        c == 0.0) {
        return -1.0;
    }
    if (b == 0.0) {
        s = -c / a > 0.0 ? log(-c / a) : -1.0;
        return s > 0.0 ? s / k : -1.0;
    }
    q = a / b;
    negative = c * b > 0.0;
    L = log(fabs(c / b)) + q;
    if (negative && L > -1.0) { /* z < -1/e: no real root */
        return -1.0;
    }
    lower = negative && q < -1.0 && b * (a + c) > 0.0; /* W_-1 gives the first root */
    if (fabs(q) > GEARSYM_NEAR && (lower ? q < 0.0 : q > 0.0)) {
        /* near the c1 = 0 root s = log(-c/a): iterate on s itself (u - q would cancel) */
        if (!(-c / a > 0.0)) {
            return -1.0;
        }
        x = log(-c / a);
        x = log(fabs(c / (a + b * x)));
        s = halley(x, a, b, log(fabs(c)), 2);
    } else {
        s = halley(w_guess(L, negative, lower), 0.0, 1.0, L, 2) - q;
    }
    /* a root too late for a double (absurd coefficients) is none */
    return s > 0.0 && isfinite(s / k) ? s / k : -1.0;
}

/* phi2 by its Taylor polynomial or one expm1; phi1 = 1 + x phi2 (gearsym.runtime._phis). */
double gearsym_phi2(double x)
{
    if (fabs(x) < GEARSYM_SMALL) {
        return 0.5 + x * (1.0 / 6 + x * (1.0 / 24 + x * (1.0 / 120 + x / 720)));
    }
    return (expm1(x) / x - 1.0) / x;
}

double gearsym_phi1(double x)
{
    return 1.0 + x * gearsym_phi2(x);
}

/* f, f' and f'' = (f2 - k f1) exp(-k t) of gearsym_sync_residual at t. */
static double sync_derivatives(const double f[4], double t, double *df, double *d2f)
{
    const double x = -f[3] * t, p2 = gearsym_phi2(x), p1 = 1.0 + x * p2;
    const double u = f[2] - f[3] * f[1];
    if (df) {
        *df = f[1] + u * t * p1;
    }
    if (d2f) {
        *d2f = u * (1.0 + x * p1);
    }
    return f[0] + t * (f[1] * p1 + f[2] * t * p2);
}

double gearsym_sync_residual(const double f[4], double t, double *df)
{
    if (f == NULL) {
        if (df) {
            *df = NAN;
        }
        return NAN;
    }
    return sync_derivatives(f, t, df, NULL);
}

/* Smallest t > 0 with a t^2 + b t + c = 0, or -1; the larger root first (no cancellation). */
static double quadratic_time(double a, double b, double c)
{
    double disc, q, r1, r2;
    if (a == 0.0) {
        return (b != 0.0 && -c / b > 0.0) ? -c / b : -1.0;
    }
    disc = b * b - 4.0 * a * c;
    if (!(disc >= 0.0)) {
        return -1.0;
    }
    q = -0.5 * (b + (b >= 0.0 ? sqrt(disc) : -sqrt(disc)));
    r1 = q / a;
    r2 = q != 0.0 ? c / q : -1.0;
    if (r1 > 0.0 && (r2 <= 0.0 || r1 < r2)) {
        return r1;
    }
    return r2 > 0.0 ? r2 : -1.0;
}

/* Halley steps on f from x until Halley's error estimate K d^3 (K = (f''/2f')^2 - f'''/6f',
 * f''' = -k f'') is below 1e-13 x, on the exponential form c0 + c1 t + c2 exp(-k t) where
 * k x >= 0.01 (its terms cancel only where k t is small), else on the phi form. Returns the
 * root where the steps converged to a root (not to an extremum, Halley's other fixed point:
 * the Newton step there is small too) that is the first one (where f is concave, the one
 * it crosses away from sign(f0), before its maximum), else -1 (gearsym.runtime._halley). */
static double halley_first_root(const double f[4], double x, int concave)
{
    const double k = f[3];
    const int exponential = k * x >= GEARSYM_SMALL;
    const double c1 = exponential ? f[2] / k : 0.0;
    const double c2 = exponential ? (c1 - f[1]) / k : 0.0;
    const double c0 = f[0] - c2;
    int i;
    for (i = 0; i < 5; ++i) {
        double fv, df, d2f, step, r, err;
        GEARSYM_COUNT();
        if (exponential) {
            const double e = c2 * exp(-k * x);
            fv = c0 + c1 * x + e;
            df = c1 - k * e;
            d2f = k * k * e;
        } else {
            fv = sync_derivatives(f, x, &df, &d2f);
        }
        step = 2.0 * fv * df / (2.0 * df * df - fv * d2f);
        x -= step;
        r = d2f / df;
        err = fabs(step) * step * step * (0.25 * r * r + fabs(k * r) / 6.0);
        if (err <= 1e-13 * x) {
            const int first = !concave || (f[0] > 0.0 ? df < 0.0 : df > 0.0);
            const int root = fabs(fv) <= 1e-3 * fabs(df) * x;
            if (x > 0.0 && first && root && (exponential || k * x < 2.0 * GEARSYM_SMALL)) {
                return x;
            }
            return -1.0;
        }
        if (!isfinite(x)) {
            return -1.0;
        }
    }
    return -1.0;
}

/* The closed-form root: Lambert W (k > 0), or the quadratic itself (k = 0). */
static double sync_time_closed(double f0, double f1, double f2, double k)
{
    double c1, c2;
    if (k == 0.0) {
        return quadratic_time(0.5 * f2, f1, f0);
    }
    c1 = f2 / k;
    c2 = (c1 - f1) / k;
    return gearsym_lambert_time(f0 - c2, c1, c2, k);
}

static double sync_time(double f0, double f1, double f2, double k);

double gearsym_sync_time(double f0, double f1, double f2, double k)
{
    const double t = sync_time(f0, f1, f2, k);
    return t > 0.0 && isfinite(t) ? t : -1.0; /* a root too late for a double is none */
}

static double sync_time(double f0, double f1, double f2, double k)
{
    /* See gearsym.runtime.sync_time and sync_exists: with s = -sign(f0), h = s f starts
     * below zero and h'' = s u exp(-k t), u = f2 - k f1, has one sign, so whether a root
     * exists is decided in closed form (the cheap cases first); the root is the
     * second-order expansion's polished by Halley steps where they converge to the first
     * root, else where f is concave they start again near its maximum, else the Lambert
     * (quadratic) root gives it. */
    const double f[4] = {f0, f1, f2, k};
    double s, u, su, t_max, x, top, rho, ratio, f_top, q;
    if (!isfinite(f0) || !isfinite(f1) || !isfinite(f2) || !(k >= 0.0) || !isfinite(k)) {
        return -1.0;
    }
    if (f0 == 0.0) {
        return sync_time_closed(f0, f1, f2, k);
    }
    s = f0 > 0.0 ? -1.0 : 1.0;
    u = f2 - k * f1;
    su = s * u;
    top = 0.0;
    if (su > 0.0) { /* convex: a root iff h grows without bound */
        if (!(s * f2 > 0.0)) {
            return -1.0;
        }
    } else if (su == 0.0) { /* linear */
        return s * f1 > 0.0 ? -f0 / f1 : -1.0;
    } else { /* concave: a root iff h rises to a maximum >= 0, or without bound */
        if (!(s * f1 > 0.0)) {
            return -1.0;
        }
        top = f2 / u; /* exp(-k t_max) = 1 + rho, exactly */
        if (!(top > 0.0) &&
            !(s * f2 > 0.0 || (f2 == 0.0 && k > 0.0 && s * (f0 * k + f1) > 0.0))) {
            return -1.0;
        }
    }
    x = quadratic_time(0.5 * u, f1, f0);
    if (x > 0.0) {
        const double t = halley_first_root(f, x, su < 0.0);
        if (t > 0.0) {
            return t;
        }
    }
    if (!(top > 0.0)) {
        return sync_time_closed(f0, f1, f2, k);
    }
    rho = k * f1 / u;
    if (fabs(rho) < 1e-8) {
        ratio = 1.0 - 0.5 * rho;
    } else {
        ratio = (rho > -0.5 ? log1p(rho) : log(top)) / rho;
    }
    t_max = -(f1 / u) * ratio;
    f_top = gearsym_sync_residual(f, t_max, NULL);
    if (!(s * f_top >= 0.0)) {
        return -1.0;
    }
    /* from the root of the parabola osculating f at its maximum */
    q = -2.0 * f_top / (u * top);
    x = t_max - sqrt(q > 0.0 ? q : 0.0);
    if (x > 0.0) {
        const double t = halley_first_root(f, x, 1);
        if (t > 0.0) {
            return t;
        }
    }
    return sync_time_closed(f0, f1, f2, k);
}

/* ------------------------------------------------ the one Dormand-Prince stepper */
static const double DP_C[6] = {0.0, 1.0 / 5, 3.0 / 10, 4.0 / 5, 8.0 / 9, 1.0};
static const double DP_A[6][5] = {
    {0, 0, 0, 0, 0},
    {1.0 / 5, 0, 0, 0, 0},
    {3.0 / 40, 9.0 / 40, 0, 0, 0},
    {44.0 / 45, -56.0 / 15, 32.0 / 9, 0, 0},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729, 0},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656}};
static const double DP_B[6] = {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784,
                               11.0 / 84};
static const double DP_E[7] = {71.0 / 57600, 0.0, -71.0 / 16695, 71.0 / 1920,
                               -17253.0 / 339200, 22.0 / 525, -1.0 / 40};

double gearsym_dopri_step(gearsym_rhs f, const void *law, double t, double w, double d,
                          double h, double rtol, double atol, double *w1, double *d1)
{
    double k[7], err, scale, s;
    int i, j;
    if (f == NULL || w1 == NULL || d1 == NULL || !isfinite(t) || !isfinite(w) ||
        !isfinite(d) || !isfinite(h) || !isfinite(rtol) || !isfinite(atol)) {
        if (w1) {
            *w1 = NAN;
        }
        if (d1) {
            *d1 = NAN;
        }
        return NAN;
    }
    GEARSYM_COUNT();
    k[0] = d;
    for (i = 1; i < 6; ++i) {
        s = 0.0;
        for (j = 0; j < i; ++j) {
            s += DP_A[i][j] * k[j];
        }
        k[i] = f(law, t + DP_C[i] * h, w + h * s);
    }
    s = 0.0;
    for (j = 0; j < 6; ++j) {
        s += DP_B[j] * k[j];
    }
    *w1 = w + h * s;
    *d1 = f(law, t + h, *w1);
    k[6] = *d1;
    err = 0.0;
    for (j = 0; j < 7; ++j) {
        err += DP_E[j] * k[j];
    }
    scale = atol + rtol * (fabs(w) > fabs(*w1) ? fabs(w) : fabs(*w1));
    return fabs(h * err) / scale;
}

double gearsym_next_step(double h, double err)
{
    const double f = 0.9 * pow(err > 1e-10 ? err : 1e-10, -0.2);
    return h * (f < 0.2 ? 0.2 : (f > 5.0 ? 5.0 : f));
}

double gearsym_hermite_zero(double y0, double d0, double y1, double d1, double h)
{
    double s;
    int i;
    if (!isfinite(y0) || !isfinite(d0) || !isfinite(y1) || !isfinite(d1) || !isfinite(h)) {
        return NAN;
    }
    s = y1 > y0 ? -y0 / (y1 - y0) : 0.0;
    s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
    for (i = 0; i < 4; ++i) {
        const double s2 = s * s, s3 = s2 * s;
        const double v = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * d0
                         + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * d1;
        const double dv = (6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * h * d0
                          + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * h * d1;
        GEARSYM_COUNT();
        if (fabs(dv) > 0.0) {
            s -= v / dv;
        }
        s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
    }
    return s;
}

int gearsym_theorem1(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                     double a_out, double T_o, double t_tr, double *P_required,
                     double *P_limit)
{
    double end[3], cond[GEARSYM_N_CONDITIONS], w_out, w_in, avail;
    if (P_required == NULL || P_limit == NULL) {
        return GEARSYM_BAD_INPUT;
    }
    *P_required = NAN;
    *P_limit = NAN;
    if (!scenario_valid(w_out0, a_out, T_o) || !in_range(t_tr, 1e-4, 60.0) ||
        !gearsym_motor_valid(m) || !gearsym_constants_valid(c)) {
        return GEARSYM_BAD_INPUT;
    }
    w_out = w_out0 + a_out * t_tr;
    w_in = c->r_A * w_out;
    gearsym_cform_theorem1(c, w_out, a_out, T_o, end);
    avail = gearsym_torque_available(m, w_in);
    if (!isfinite(end[GEARSYM_THEOREM1_P_M]) || !isfinite(end[GEARSYM_THEOREM1_T_M]) ||
        !isfinite(w_in)) {
        return GEARSYM_BAD_INPUT; /* finite but absurd inputs: no verdict from an overflow */
    }
    *P_required = end[GEARSYM_THEOREM1_P_M];
    *P_limit = w_in * avail;
    gearsym_cform_conditions(c, cond);
    /* theorem1_batch's applies: the one-way element freewheels as the input slows below
     * gear-A speed (k_A > 0), and T_A = 0 maximises P_m */
    if (!(c->k_A > 0.0) || !(cond[GEARSYM_CONDITION_POWER_PEAKS_AT_RELEASE] > 0.0)) {
        return GEARSYM_NO_VERDICT;
    }
    return (end[GEARSYM_THEOREM1_T_M] <= avail && w_in <= m->w_max) ? GEARSYM_FEASIBLE
                                                                   : GEARSYM_INFEASIBLE;
}

static double sign_of(double x)
{
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

/* Whether the slipping off-going friction element only brakes (torque with the sign of its
 * slip) along the closed-form inertia phase at T_max on [0, t_s]: there
 * h(t) = sign * T_A(t) = alpha + beta t + gamma f(t), h'' = gamma u exp(-k t) with
 * u = f2 - k f1, so its minimum is at an end, or, where h is convex and falls at t = 0, at
 * its stationary point f'(t) = -beta/gamma (numeric/theorem3.py _brakes_along). The gains
 * of T_A are SymPy's (gearsym_cform_open_B_affine, in the plan). */
static int brakes_along(const gearsym_theorem3_plan *p, const double f[4], double w_out0,
                        double a_out, double T_o, double t_s)
{
    const double alpha = p->alpha[0] + p->alpha[1] * w_out0 + p->alpha[2] * a_out
                         + p->alpha[3] * T_o;
    const double beta = p->alpha[1] * a_out, gamma = p->gamma, k = f[3];
    const double u = f[2] - k * f[1];
    const double tol = -1e-9 * (1.0 + fabs(alpha));
    double lo = alpha + gamma * f[0];
    const double v1 = alpha + beta * t_s; /* f(t_s) = 0 at the root */
    if (v1 < lo) {
        lo = v1;
    }
    if (lo < tol) {
        return 0;
    }
    if (gamma * u > 0.0 && beta + gamma * f[1] < 0.0) { /* convex, falling at t = 0 */
        const double y = (-beta / gamma - f[1]) / u, ky = k * y;
        const double t_star = fabs(ky) < 1e-8 ? y * (1.0 + ky / 2) : -log1p(-ky) / k;
        if (t_star > 0.0 && t_star < t_s) {
            const double vs = alpha + beta * t_star
                              + gamma * gearsym_sync_residual(f, t_star, NULL);
            if (vs < lo) {
                lo = vs;
            }
        }
    }
    return lo >= tol;
}

/* Theorem 3's inertia phase under the held-torque law (numeric/theorem3.py
 * held_torque_law): T_max, lowered to the torque that zeroes the off-going torque where T_max
 * would make that friction element drive, never above the motor limit. T_A and w_in' are
 * affine in (w_in, w_out, T_m) with the scenario's a_out and T_o folded into the offsets. */
typedef struct {
    double a0, aw, ao, aT; /* T_A = a0 + aw w_in + ao w_out + aT T_m */
    double d0, dw, dO, dT; /* w_in' = d0 + dw w_in + dO w_out + dT T_m */
    double sign, w_out0, a_out, w_cap;
    const gearsym_motor *m;
} held_law;

static double held_torque(const held_law *L, double t, double w)
{
    const double T_A = L->a0 + L->aw * w + L->ao * (L->w_out0 + L->a_out * t) + L->aT * L->m->T_max;
    const double avail = gearsym_torque_available(L->m, w);
    double T = L->m->T_max;
    if (L->aT != 0.0 && L->sign * T_A < 0.0) {
        T -= T_A / L->aT;
    }
    T = T < avail ? T : avail;
    if (L->a_out < 0.0 && w >= L->w_cap && L->dT != 0.0) {
        /* the output slows down: hold the input below n_max until gear-B speed comes down */
        const double w_out = L->w_out0 + L->a_out * t;
        const double T_hold = -(L->d0 + L->dw * w + L->dO * w_out) / L->dT;
        T = T < T_hold ? T : T_hold;
        T = T > -avail ? T : -avail;
    }
    return T;
}

/* sign * T_A under the law at (t, w), and its scale |T_A| + |aT T_m| (held_torque_batch's
 * brake); *at_zero set where the law holds the motor below T_avail(w) at T_A = 0. */
static double held_brake(const held_law *L, double t, double w, double *scale, int *at_zero)
{
    const double T = held_torque(L, t, w);
    const double T_A0 = L->a0 + L->aw * w + L->ao * (L->w_out0 + L->a_out * t);
    const double T_A = T_A0 + L->aT * T;
    const double sc = fabs(T_A) + fabs(L->aT * T);
    if (sc > *scale) {
        *scale = sc;
    }
    if (L->aT != 0.0 && L->sign * (T_A0 + L->aT * L->m->T_max) < 0.0 &&
        T < gearsym_torque_available(L->m, w)) {
        *at_zero = 1;
    }
    return L->sign * T_A;
}

static double held_rhs(const held_law *L, double t, double w)
{
    return L->d0 + L->dw * w + L->dO * (L->w_out0 + L->a_out * t) + L->dT * held_torque(L, t, w);
}

static double held_rhs_of(const void *law, double t, double w)
{
    return held_rhs((const held_law *)law, t, w);
}

static double held_brake_of(const void *law, double t, double w, double *scale, int *at_zero)
{
    return held_brake((const held_law *)law, t, w, scale, at_zero);
}

#define GEARSYM_HELD_SPENT (-2) /* phase_sync: the step budget spent */

/* An inertia-phase law for phase_sync: w_in' and the admissibility measure (the off-going
 * element's sign * T_A, >= 0 where it only brakes, and its scale; held_torque_batch's
 * brake). */
typedef double (*gearsym_brake)(const void *law, double t, double w, double *scale,
                                int *at_zero);

/* The cubic Hermite interpolant of a step at fraction s (numeric/ode.py hermite). */
static double hermite_at(double y0, double d0, double y1, double d1, double h, double s)
{
    const double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * y1
           + (s3 - s2) * h * d1;
}

/* The fraction in (0, 1) where the step's Hermite cubic has its interior maximum, or 0 if it
 * has none: y(s) = a s^3 + b s^2 + c s + y0, y' = 3a s^2 + 2b s + c. */
static double hermite_top(double y0, double d0, double y1, double d1, double h)
{
    const double c = h * d0, a = 2 * y0 + c - 2 * y1 + h * d1;
    const double b = -3 * y0 - 2 * c + 3 * y1 - h * d1, disc = b * b - 3 * a * c;
    double q, r[2];
    int i;
    if (!(disc >= 0.0)) {
        return 0.0;
    }
    q = -(b + (b < 0.0 ? -sqrt(disc) : sqrt(disc)));
    r[0] = a != 0.0 ? q / (3 * a) : -1.0;
    r[1] = q != 0.0 ? c / q : -1.0;
    for (i = 0; i < 2; ++i) { /* the maximum: y'' = 6a s + 2b < 0 */
        if (r[i] > 0.0 && r[i] < 1.0 && 6 * a * r[i] + 2 * b < 0.0) {
            return r[i];
        }
    }
    return 0.0;
}

/* Dormand-Prince 5(4) with error control from gear-A speed until gear-B speed (the method,
 * tolerances and step rule of numeric/theorem3.py held_torque_batch: gearsym_dopri_step,
 * gearsym_next_step), the crossing located on the accepted step by Newton on its cubic
 * Hermite interpolant. The law's admissibility (brake) and the motor speed are checked at
 * the start, at every accepted step and at the synchronisation (held_torque_batch's brakes
 * and w_peak). At most min(GEARSYM_MAX_STEPS, *steps_left) step attempts, subtracted from
 * *steps_left. Returns 1 and the sync time in *t_s, the highest motor speed in *w_peak; 0 if
 * the input does not synchronise within the horizon; -1 where the law is not admissible
 * somewhere (the off-going element would have to drive); GEARSYM_HELD_SPENT where the steps
 * ran out first. *at_zero: brake's flag (the held law at the off-going zero torque). */
static int phase_sync(gearsym_rhs rhs, gearsym_brake brake, const void *law,
                      const gearsym_constants *c, double w_out0, double a_out,
                      long *steps_left, double *t_s, double *w_peak, int *at_zero)
{
    double t = 0.0, w, d, h = 1e-3, low, scale = 0.0;
    long budget = *steps_left < GEARSYM_MAX_STEPS ? *steps_left : GEARSYM_MAX_STEPS, taken = 0;
    int synced = 0;
    w = c->r_A * w_out0;
    *w_peak = w;
    *at_zero = 0;
    low = brake(law, t, w, &scale, at_zero);
    d = rhs(law, t, w);
    while (t < GEARSYM_HELD_HORIZON - 1e-12) {
        double w1, d1, err, gap0, gap1, hh = h;
        if (taken >= budget) {
            *steps_left -= taken;
            return GEARSYM_HELD_SPENT;
        }
        ++taken;
        if (hh > GEARSYM_HELD_MAX_STEP) {
            hh = GEARSYM_HELD_MAX_STEP;
        }
        if (hh > GEARSYM_HELD_HORIZON - t) {
            hh = GEARSYM_HELD_HORIZON - t;
        }
        err = gearsym_dopri_step(rhs, law, t, w, d, hh, GEARSYM_HELD_RTOL, GEARSYM_HELD_ATOL,
                                 &w1, &d1);
        h = gearsym_next_step(hh, err);
        if (!(err <= 1.0)) {
            if (!isfinite(err)) {
                *steps_left -= taken;
                return 0;
            }
            continue;
        }
        gap0 = w - c->r_B * (w_out0 + a_out * t);
        gap1 = w1 - c->r_B * (w_out0 + a_out * (t + hh));
        if (gap0 < 0.0 && gap1 < 0.0) {
            /* a gap that touches zero and turns back inside the step synchronises too
             * (numeric/ode.py first_zero): the step ends at the cubic's top */
            const double top = hermite_top(gap0, d - c->r_B * a_out, gap1,
                                           d1 - c->r_B * a_out, hh);
            if (top > 0.0) {
                gap1 = hermite_at(gap0, d - c->r_B * a_out, gap1, d1 - c->r_B * a_out, hh,
                                  top);
                if (gap1 >= 0.0) {
                    hh *= top;
                    w1 = gap1 + c->r_B * (w_out0 + a_out * (t + hh));
                    d1 = rhs(law, t + hh, w1);
                }
            }
        }
        if (gap0 < 0.0 && gap1 >= 0.0) { /* Newton on the Hermite cubic of the gap */
            const double s = gearsym_hermite_zero(gap0, d - c->r_B * a_out, gap1,
                                                  d1 - c->r_B * a_out, hh);
            *t_s = t + s * hh;
            synced = 1;
            {
                const double w_s = c->r_B * (w_out0 + a_out * *t_s);
                const double b = brake(law, *t_s, w_s, &scale, at_zero);
                low = b < low ? b : low;
                *w_peak = w_s > *w_peak ? w_s : *w_peak;
            }
            break;
        }
        {
            const double b = brake(law, t + hh, w1, &scale, at_zero);
            low = b < low ? b : low;
            *w_peak = w1 > *w_peak ? w1 : *w_peak;
        }
        t += hh;
        w = w1;
        d = d1;
    }
    *steps_left -= taken;
    if (!(low >= -1e-9 * (1.0 + scale))) {
        return -1;
    }
    return synced;
}

/* The inertia phase under the held-torque law (phase_sync), as held_torque_batch. */
static int held_torque_sync(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                            double a_out, double T_o, long *steps_left, double *t_s,
                            double *w_peak, int *at_zero)
{
    held_law L;
    double g[12];
    gearsym_cform_open_B_affine(c, g);
    L.aw = g[GEARSYM_OPEN_B_AFFINE_T_A_BY_W_IN];
    L.ao = g[GEARSYM_OPEN_B_AFFINE_T_A_BY_W_OUT];
    L.aT = g[GEARSYM_OPEN_B_AFFINE_T_A_BY_T_M];
    L.a0 = g[GEARSYM_OPEN_B_AFFINE_T_A] + g[GEARSYM_OPEN_B_AFFINE_T_A_BY_DW_OUT] * a_out
           + g[GEARSYM_OPEN_B_AFFINE_T_A_BY_T_O] * T_o;
    L.dw = g[GEARSYM_OPEN_B_AFFINE_DW_IN_BY_W_IN];
    L.dO = g[GEARSYM_OPEN_B_AFFINE_DW_IN_BY_W_OUT];
    L.dT = g[GEARSYM_OPEN_B_AFFINE_DW_IN_BY_T_M];
    L.d0 = g[GEARSYM_OPEN_B_AFFINE_DW_IN] + g[GEARSYM_OPEN_B_AFFINE_DW_IN_BY_DW_OUT] * a_out
           + g[GEARSYM_OPEN_B_AFFINE_DW_IN_BY_T_O] * T_o;
    L.sign = sign_of(c->k_A);
    L.w_out0 = w_out0;
    L.a_out = a_out;
    L.w_cap = m->w_max * (1.0 - GEARSYM_HOLD_MARGIN);
    L.m = m;
    return phase_sync(held_rhs_of, held_brake_of, &L, c, w_out0, a_out, steps_left, t_s, w_peak,
                      at_zero);
}

/* Theorem 3's vertex law (numeric/vertex_law.py; docs/theorem3.md, "Early on-coming
 * torque"): the on-coming friction element free to slip, the largest w_in' over the polygon
 * of admissible (T_m, T_A, T_B) with the output on Definition 1's trajectory, at one of its
 * vertices (SymPy's closed forms, gearsym_cform_inertia_vertices_affine), and where the
 * output slows down the hold below n_max once there. */
#define GEARSYM_VERTEX_TOL 1e-9 /* vertex_law.TOL: relative slack of the admissibility tests */
#define GEARSYM_N_VERTICES 5

typedef struct {
    double g[36]; /* gearsym_cform_inertia_vertices_affine */
    double sA, sB;
    int unbounded_below; /* a tie-up slows the input without bound: any hold is reachable */
    double w_out0, a_out, T_o, w_cap;
    const gearsym_motor *m;
} vertex_law;

/* The tie-up's change of w_in' (vertex_law.tie_up_rate); *none set where the polygon has no
 * unbounded direction (the on-coming element would drive). C7, C8 != 0. */
static double tie_up_rate(const gearsym_constants *c, int *none)
{
    const double sA = sign_of(c->k_A), sB = sign_of(c->k_B);
    *none = sA * sB * c->C7 / c->C8 < 0.0;
    return sA * (c->C3 - c->C4 * c->C7 / c->C8);
}

/* Whether the vertex law is Theorem 3's (vertex_law.applies, early_on_coming_slows_held_input
 * failing and the on-coming element a friction one being the caller's): every vertex exists
 * (C5, C7, C8 != 0) and no tie-up speeds the input. */
static int vertex_law_applies(const gearsym_constants *c)
{
    int none;
    double rate;
    if (c->C5 == 0.0 || c->C7 == 0.0 || c->C8 == 0.0) {
        return 0;
    }
    rate = tie_up_rate(c, &none);
    return none || rate <= 0.0;
}

/* off + gains . (w_in, w_out, dw_out, T_m, T_o), the exact zero gains skipped (vertex_law._eval) */
static double affine5(const double *f, double w, double w_out, double a, double T_m, double T_o)
{
    const double x[5] = {w, w_out, a, T_m, T_o};
    double out = f[0];
    int i;
    for (i = 0; i < 5; ++i) {
        if (f[i + 1] != 0.0) {
            out = out + f[i + 1] * x[i];
        }
    }
    return out;
}

/* The law at (t, w) (VertexLaw.evaluate and _vertex_parts): returns w_in', writes the chosen
 * vertex's T_m and T_A and whether any vertex is admissible. */
static double vertex_state(const vertex_law *V, double t, double w, double *T_m, double *T_A,
                           int *any)
{
    /* the vertices in vertex_law.VERTICES' order (the first of equal rates wins): the motor
     * torque's bound (0: the held vertex, its torque free) and the free torque's form */
    static const double bound[GEARSYM_N_VERTICES] = {1.0, 1.0, 0.0, -1.0, -1.0};
    static const int form[GEARSYM_N_VERTICES] = {
        GEARSYM_INERTIA_VERTICES_AFFINE_T_A_OPEN, GEARSYM_INERTIA_VERTICES_AFFINE_T_B_EARLY,
        GEARSYM_INERTIA_VERTICES_AFFINE_T_M_HELD, GEARSYM_INERTIA_VERTICES_AFFINE_T_A_OPEN,
        GEARSYM_INERTIA_VERTICES_AFFINE_T_B_EARLY};
    const double T_av = gearsym_torque_available(V->m, w);
    const double w_out = V->w_out0 + V->a_out * t;
    double best_rate = -INFINITY, lowest = INFINITY, rate0 = 0.0, rate;
    int i, best = -1;
    *any = 0;
    for (i = 0; i < GEARSYM_N_VERTICES; ++i) {
        const double *f = V->g + form[i];
        const double Tm_x = bound[i] * T_av; /* the motor torque in the forms (0: held) */
        const double free = affine5(f, w, w_out, V->a_out, Tm_x, V->T_o);
        const double r = affine5(f + 6, w, w_out, V->a_out, Tm_x, V->T_o);
        const double tm = bound[i] != 0.0 ? Tm_x : free;
        const double ta = form[i] == GEARSYM_INERTIA_VERTICES_AFFINE_T_A_OPEN ? free : 0.0;
        const double tb = form[i] == GEARSYM_INERTIA_VERTICES_AFFINE_T_B_EARLY ? free : 0.0;
        const double scale = 1.0 + fabs(tm) + T_av;
        if (i == 0) { /* no vertex admissible: vertex 0's (np.argmax of all -inf) */
            rate0 = r;
            *T_m = tm;
            *T_A = ta;
        }
        if (isfinite(r) && V->sA * ta >= -GEARSYM_VERTEX_TOL * scale &&
            -V->sB * tb >= -GEARSYM_VERTEX_TOL * scale &&
            fabs(tm) <= T_av * (1.0 + GEARSYM_VERTEX_TOL) + GEARSYM_VERTEX_TOL) {
            *any = 1;
            if (best < 0 || r > best_rate) {
                best = i;
                best_rate = r;
                *T_m = tm;
                *T_A = ta;
            }
            lowest = r < lowest ? r : lowest;
        }
    }
    if (!*any) {
        return rate0; /* any finite rate: the step's check (vertex_brake) rejects the state */
    }
    if (V->unbounded_below) {
        lowest = -INFINITY;
    }
    rate = best_rate;
    if (V->a_out < 0.0 && w >= V->w_cap) { /* hold the input at n_max where the polygon can */
        rate = rate < 0.0 ? rate : 0.0;
        rate = rate > lowest ? rate : lowest;
    }
    return rate;
}

static double vertex_rhs_of(const void *law, double t, double w)
{
    double T_m, T_A;
    int any;
    return vertex_state((const vertex_law *)law, t, w, &T_m, &T_A, &any);
}

/* sign * T_A at the law's vertex (>= 0 by construction), -INFINITY where no actuation is
 * admissible; its scale |T_A| + |T_m| */
static double vertex_brake_of(const void *law, double t, double w, double *scale, int *at_zero)
{
    const vertex_law *V = (const vertex_law *)law;
    double T_m, T_A, sc;
    int any;
    (void)at_zero;
    vertex_state(V, t, w, &T_m, &T_A, &any);
    sc = fabs(T_A) + fabs(T_m);
    if (sc > *scale) {
        *scale = sc;
    }
    if (!any) {
        return -INFINITY;
    }
    return V->sA * T_A > 0.0 ? V->sA * T_A : 0.0;
}

/* Theorem 3's verdict under the vertex law (theorem3_batch's ``early`` points): the verdict
 * codes of theorem3_planned, t_s written where the input synchronises. */
static int vertex_verdict(const gearsym_theorem3_plan *p, double w_out0, double a_out,
                          double T_o, double max_sync, long *steps_left, double *t_s)
{
    const gearsym_constants *c = p->c;
    vertex_law V;
    double best = -1.0, w_peak, w_sync;
    int none, rc, at_zero;
    gearsym_cform_inertia_vertices_affine(c, V.g);
    V.sA = sign_of(c->k_A);
    V.sB = sign_of(c->k_B);
    V.unbounded_below = tie_up_rate(c, &none) < 0.0 && !none;
    V.w_out0 = w_out0;
    V.a_out = a_out;
    V.T_o = T_o;
    V.w_cap = p->m.w_max * (1.0 - GEARSYM_HOLD_MARGIN);
    V.m = &p->m;
    rc = phase_sync(vertex_rhs_of, vertex_brake_of, &V, c, w_out0, a_out, steps_left, &best,
                    &w_peak, &at_zero);
    if (rc == GEARSYM_HELD_SPENT) {
        return GEARSYM_NOT_DECIDED;
    }
    *t_s = best;
    if (rc < 0) {
        return GEARSYM_NOT_APPLICABLE; /* somewhere no actuation is admissible */
    }
    if (rc == 0) {
        return GEARSYM_INFEASIBLE;
    }
    w_sync = c->r_B * (w_out0 + a_out * best);
    w_peak = w_sync > w_peak ? w_sync : w_peak;
    return w_peak > p->m.w_max || best > max_sync ? GEARSYM_INFEASIBLE : GEARSYM_FEASIBLE;
}

int gearsym_theorem3_prepare(const gearsym_constants *c, const gearsym_motor *m,
                             gearsym_theorem3_plan *p)
{
    double cond[GEARSYM_N_CONDITIONS], s[24], g[12];
    int j;
    if (p == NULL) {
        return GEARSYM_BAD_INPUT;
    }
    p->c = c;
    p->status = 0;
    if (!gearsym_motor_valid(m) || !gearsym_constants_valid(c)) {
        p->status = GEARSYM_BAD_INPUT;
        return p->status;
    }
    p->m = *m;
    gearsym_cform_conditions(c, cond);
    p->held_slows = cond[GEARSYM_CONDITION_EARLY_ON_COMING_SLOWS_HELD_INPUT] > 0.0;
    if (!(cond[GEARSYM_CONDITION_MOTOR_DRIVES_INPUT_B_OPEN] > 0.0 &&
          cond[GEARSYM_CONDITION_EARLY_ON_COMING_SLOWS_INPUT] > 0.0)) {
        p->status = GEARSYM_NO_VERDICT;
    }
    /* the sync coefficients are affine in the scenario, at w_in0 = r_A w_out0, T_m = T_max */
    gearsym_cform_sync_coefficients_affine(c, s);
    for (j = 0; j < 3; ++j) {
        const double *r = s + 6 * j; /* out, /w_in0, /w_out0, /a_out, /T_m, /T_o */
        p->f[j][0] = r[0] + r[4] * m->T_max;
        p->f[j][1] = r[1] * c->r_A + r[2];
        p->f[j][2] = r[3];
        p->f[j][3] = r[5];
    }
    p->k = s[GEARSYM_SYNC_COEFFICIENTS_AFFINE_K];
    if (!isfinite(p->k)) {
        p->status = GEARSYM_NO_VERDICT;
    }
    /* sign * T_A = alpha + beta t + gamma f(t) along the inertia phase (brakes_along) */
    gearsym_cform_open_B_affine(c, g);
    p->sign = sign_of(c->k_A);
    p->alpha[0] = p->sign * (g[GEARSYM_OPEN_B_AFFINE_T_A]
                             + g[GEARSYM_OPEN_B_AFFINE_T_A_BY_T_M] * m->T_max);
    p->alpha[1] = p->sign * (g[GEARSYM_OPEN_B_AFFINE_T_A_BY_W_IN] * c->r_B
                             + g[GEARSYM_OPEN_B_AFFINE_T_A_BY_W_OUT]);
    p->alpha[2] = p->sign * g[GEARSYM_OPEN_B_AFFINE_T_A_BY_DW_OUT];
    p->alpha[3] = p->sign * g[GEARSYM_OPEN_B_AFFINE_T_A_BY_T_O];
    p->gamma = p->sign * g[GEARSYM_OPEN_B_AFFINE_T_A_BY_W_IN];
    return p->status;
}

static int theorem3_planned(const gearsym_theorem3_plan *p, double w_out0, double a_out,
                            double T_o, double max_sync, long *steps_left, double *t_s)
{
    double f[4], best, w_sync, w_peak;
    int j, unproved = 0;
    if (t_s == NULL) {
        return GEARSYM_BAD_INPUT;
    }
    *t_s = -1.0;
    if (p == NULL || !scenario_valid(w_out0, a_out, T_o)) {
        return GEARSYM_BAD_INPUT;
    }
    if (p->status != 0) {
        return p->status;
    }
    if (!gearsym_constants_valid(p->c) || !gearsym_motor_valid(&p->m)) {
        return GEARSYM_BAD_INPUT; /* a plan not filled by gearsym_theorem3_prepare */
    }
    for (j = 0; j < 3; ++j) {
        f[j] = p->f[j][0] + p->f[j][1] * w_out0 + p->f[j][2] * a_out + p->f[j][3] * T_o;
    }
    f[3] = p->k;
    best = w_sync = w_peak = -1.0;
    if (p->k >= 0.0) { /* the closed form is for k >= 0; k < 0 is integrated */
        best = gearsym_sync_time(f[0], f[1], f[2], f[3]);
        if (best <= 0.0) {
            return GEARSYM_INFEASIBLE;
        }
        w_sync = p->c->r_B * (w_out0 + a_out * best);
        w_peak = w_sync;
    }
    /* The closed form decides where its premises hold along it (theorem3_batch's
     * closed_form): the output does not slow down (so the motor stays below w_sync), the
     * motor stays torque limited, and T_max keeps the off-going element braking. Elsewhere
     * the largest admissible torque (the held-torque law, T_avail(w)) is integrated. */
    if (!(p->k >= 0.0 && a_out >= 0.0 && p->m.T_max * w_sync <= p->m.P_max &&
          brakes_along(p, f, w_out0, a_out, T_o, best))) {
        int held, at_zero;
        best = -1.0; /* written only where the input synchronises */
        held = held_torque_sync(p->c, &p->m, w_out0, a_out, T_o, steps_left, &best, &w_peak,
                                &at_zero);
        if (held == GEARSYM_HELD_SPENT) {
            return GEARSYM_NOT_DECIDED;
        }
        if (held < 0) {
            *t_s = best; /* the time under the law, though the premise fails */
            return GEARSYM_NOT_APPLICABLE;
        }
        /* held at T_A = 0 where an early on-coming torque speeds the input (the held
         * premise fails): the law is not the fastest phase, its "infeasible" unproved */
        unproved = at_zero && !p->held_slows;
        if (held == 0) {
            w_peak = INFINITY; /* not synchronised: as infeasible as over n_max */
        } else {
            w_sync = p->c->r_B * (w_out0 + a_out * best);
            w_peak = w_sync > w_peak ? w_sync : w_peak;
        }
        /* there the vertex law decides instead (theorem3_batch's ``early``), or no verdict */
        if (unproved && (w_peak > p->m.w_max || best > max_sync) &&
            vertex_law_applies(p->c)) {
            return vertex_verdict(p, w_out0, a_out, T_o, max_sync, steps_left, t_s);
        }
        if (held == 0) {
            return unproved ? GEARSYM_NO_VERDICT : GEARSYM_INFEASIBLE;
        }
    }
    if (w_peak > p->m.w_max && unproved) {
        return GEARSYM_NO_VERDICT; /* no verdict: t_s stays -1 */
    }
    *t_s = best;
    if (w_peak > p->m.w_max || best > max_sync) {
        return GEARSYM_INFEASIBLE;
    }
    return GEARSYM_FEASIBLE;
}

int gearsym_theorem3_planned(const gearsym_theorem3_plan *p, double w_out0, double a_out,
                             double T_o, double *t_s)
{
    long steps = GEARSYM_MAX_STEPS;
    return theorem3_planned(p, w_out0, a_out, T_o, INFINITY, &steps, t_s);
}

/* gearsym_theorem3_within, and with one_way for a one-way on-coming element, with a
 * synchronisation slower than max_sync infeasible. */
static int theorem3_within(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                           double a_out, double T_o, double max_sync, long *steps_left,
                           double *t_s, int one_way)
{
    gearsym_theorem3_plan p;
    if (steps_left == NULL || *steps_left < 0) {
        if (t_s) {
            *t_s = -1.0;
        }
        return GEARSYM_BAD_INPUT;
    }
    gearsym_theorem3_prepare(c, m, &p); /* both halves check their inputs */
    if (one_way) {
        p.held_slows = 1; /* a slipping one-way element carries no torque: no early torque */
    }
    return theorem3_planned(&p, w_out0, a_out, T_o, max_sync, steps_left, t_s);
}

int gearsym_theorem3_within(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                            double a_out, double T_o, long *steps_left, double *t_s)
{
    return theorem3_within(c, m, w_out0, a_out, T_o, INFINITY, steps_left, t_s, 0);
}

int gearsym_theorem3_max_sync_within(const gearsym_constants *c, const gearsym_motor *m,
                                     double w_out0, double a_out, double T_o,
                                     double max_sync_time, long *steps_left, double *t_s)
{
    if (!(max_sync_time > 0.0)) { /* NAN too; +INFINITY: no limit */
        if (t_s) {
            *t_s = -1.0;
        }
        return GEARSYM_BAD_INPUT;
    }
    return theorem3_within(c, m, w_out0, a_out, T_o, max_sync_time, steps_left, t_s, 0);
}

int gearsym_theorem3_one_way_within(const gearsym_constants *c, const gearsym_motor *m,
                                    double w_out0, double a_out, double T_o, long *steps_left,
                                    double *t_s)
{
    return theorem3_within(c, m, w_out0, a_out, T_o, INFINITY, steps_left, t_s, 1);
}

int gearsym_theorem3(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                     double a_out, double T_o, double *t_s)
{
    long steps = GEARSYM_MAX_STEPS;
    return gearsym_theorem3_within(c, m, w_out0, a_out, T_o, &steps, t_s);
}
