#include <math.h>

#include "gearsym_runtime.h"

#define GEARSYM_E 2.718281828459045
#define GEARSYM_NEAR 1e3 /* |a/b| beyond which the root near the c1 = 0 one is guessed */

double gearsym_torque_available(const gearsym_motor *m, double w)
{
    double by_power;
    if (isnan(w)) {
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

double gearsym_sync_time(double c0, double c1, double c2, double k)
{
    /* s = k t, a + b s + c exp(-s) = 0: see gearsym.runtime.sync_time. */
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
    return s > 0.0 ? s / k : -1.0;
}

static int finite_motor(const gearsym_motor *m)
{
    return !isnan(m->P_max) && !isnan(m->T_max) && !isnan(m->w_max) && isfinite(m->T_max);
}

int gearsym_theorem1(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                     double a_out, double T_o, double t_tr, double *P_required,
                     double *P_limit)
{
    double end[3], cond[GEARSYM_N_CONDITIONS], w_out, w_in, avail;
    *P_required = NAN;
    *P_limit = NAN;
    if (!isfinite(w_out0) || !isfinite(a_out) || !isfinite(T_o) || !isfinite(t_tr) ||
        !finite_motor(m)) {
        return GEARSYM_BAD_INPUT;
    }
    w_out = w_out0 + a_out * t_tr;
    w_in = c->r_A * w_out;
    gearsym_cform_theorem1(c, w_out, a_out, T_o, end);
    avail = gearsym_torque_available(m, w_in);
    *P_required = end[GEARSYM_THEOREM1_P_M];
    *P_limit = w_in * avail;
    gearsym_cform_conditions(c, cond);
    if (!(cond[GEARSYM_CONDITION_POWER_PEAKS_AT_RELEASE] > 0.0)) { /* T_A = 0 maximises P_m */
        return GEARSYM_NO_VERDICT;
    }
    return (end[GEARSYM_THEOREM1_T_M] <= avail && w_in <= m->w_max) ? GEARSYM_FEASIBLE
                                                                   : GEARSYM_INFEASIBLE;
}

/* Whether the slipping off-going friction element only brakes (torque with the sign of its
 * slip) along the closed-form inertia phase at T_max on [0, t_s]: there
 * sign * T_A(t) = A + B t + C exp(-k t), whose minimum is at an end or its stationary point.
 * The gains of T_A are SymPy's (gearsym_cform_open_B_affine). */
static int brakes_along(const gearsym_constants *c, const gearsym_motor *m, const double s[4],
                        double w_out0, double a_out, double T_o, double t_s)
{
    double g[12], A, B, C, lo, v1, ratio, gw, go;
    const double sign = c->k_A > 0.0 ? 1.0 : (c->k_A < 0.0 ? -1.0 : 0.0);
    const double k = s[GEARSYM_SYNC_COEFFICIENTS_K];
    gearsym_cform_open_B_affine(c, g);
    gw = g[GEARSYM_OPEN_B_AFFINE_T_A_BY_W_IN];
    go = g[GEARSYM_OPEN_B_AFFINE_T_A_BY_W_OUT];
    A = sign * (g[GEARSYM_OPEN_B_AFFINE_T_A] + gw * (c->r_B * w_out0 + s[0]) + go * w_out0
                + g[GEARSYM_OPEN_B_AFFINE_T_A_BY_T_M] * m->T_max
                + g[GEARSYM_OPEN_B_AFFINE_T_A_BY_DW_OUT] * a_out
                + g[GEARSYM_OPEN_B_AFFINE_T_A_BY_T_O] * T_o);
    B = sign * (gw * (c->r_B * a_out + s[1]) + go * a_out);
    C = sign * gw * s[2];
    lo = A + C;
    v1 = A + B * t_s + C * exp(-k * t_s);
    if (v1 < lo) {
        lo = v1;
    }
    ratio = B / (k * C);
    if (C != 0.0 && ratio > 0.0) {
        const double t_star = -log(ratio) / k;
        if (t_star > 0.0 && t_star < t_s) {
            const double vs = A + B * t_star + C * exp(-k * t_star);
            if (vs < lo) {
                lo = vs;
            }
        }
    }
    return lo >= -1e-9 * (1.0 + fabs(A));
}

int gearsym_theorem3(const gearsym_constants *c, const gearsym_motor *m, double w_out0,
                     double a_out, double T_o, double *t_s)
{
    double s[4], cond[GEARSYM_N_CONDITIONS], best, w_sync;
    *t_s = -1.0;
    if (!isfinite(w_out0) || !isfinite(a_out) || !isfinite(T_o) || !finite_motor(m)) {
        return GEARSYM_BAD_INPUT;
    }
    gearsym_cform_conditions(c, cond);
    if (!(cond[GEARSYM_CONDITION_MOTOR_DRIVES_INPUT_B_OPEN] > 0.0 &&
          cond[GEARSYM_CONDITION_EARLY_ON_COMING_SLOWS_INPUT] > 0.0)) {
        return GEARSYM_NO_VERDICT;
    }
    gearsym_cform_sync_coefficients(c, c->r_A * w_out0, w_out0, a_out, m->T_max, T_o, s);
    if (!(s[GEARSYM_SYNC_COEFFICIENTS_K] > 0.0)) {
        return GEARSYM_NO_VERDICT;
    }
    best = gearsym_sync_time(s[0], s[1], s[2], s[3]);
    if (best <= 0.0) {
        return GEARSYM_INFEASIBLE;
    }
    *t_s = best;
    w_sync = c->r_B * (w_out0 + a_out * best);
    if (w_sync > m->w_max) {
        return GEARSYM_INFEASIBLE;
    }
    if (m->T_max * w_sync > m->P_max || !brakes_along(c, m, s, w_out0, a_out, T_o, best)) {
        return GEARSYM_NOT_APPLICABLE;
    }
    return GEARSYM_FEASIBLE;
}
