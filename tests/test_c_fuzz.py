"""Random and extreme doubles into every public function of the C a TCU links (issue 19
item 10), under AddressSanitizer and UndefinedBehaviorSanitizer.

Every generated/c/*.c is compiled with a harness written here, with ``-fsanitize=address,
undefined -fno-sanitize-recover=all`` (any sanitizer report ends the run with a non-zero
status) and ``-DGEARSYM_COUNT_ITERATIONS`` (the runtime counts its iterations in
``gearsym_iterations``: Dormand-Prince step attempts, Halley and Newton steps, bisections,
scan samples). The harness draws its inputs from a fixed-seed generator of its own
(splitmix64): raw bit patterns (NaN payloads, infinities, subnormals, +-0, 1e308), values
in and just outside the documented ranges (gearsym_runtime.h, gearsym_boundary.h), and
perturbations of a valid case (the built-in dct and dbt, the paper's motor and vehicle, and
the dbt-derived constants on which gearsym_max_accel once ran for a minute). For each call it
checks, against rules written here from the headers (not from the C's own answers):

- the iteration count is within the function's stated bound (``*_MAX_ITERATIONS``): a
  counter, not wall time, so the test is not timed;
- a non-finite argument or constant, or one outside the stated ranges, gives
  GEARSYM_BAD_INPUT (NAN for functions returning a double), never a verdict;
- a result code is one of the documented ones; Theorem 1 never says FEASIBLE with a
  non-finite required power; Theorem 3's FEASIBLE comes with a finite t_s > 0;
- a search's FOUND value lies in [lo, hi] (both axes), AT_END is the range's end, NONE NAN.

``make test`` runs a few thousand calls; the 10^5 of the issue run under ``-m full``.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from _c_harness import CC, CDIR, SOURCES

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")

SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer"]
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", "-g",
         "-DGEARSYM_COUNT_ITERATIONS"]

HARNESS = r"""
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "gearsym_boundary.h"
#include "dbt.h"
#include "dct.h"

/* ------------------------------------------------------------------ inputs */
static uint64_t state;

static uint64_t next_u64(void)
{
    uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static double uniform(double lo, double hi)
{
    return lo + (hi - lo) * ((double)(next_u64() >> 11) / 9007199254740992.0);
}

static const double SPECIAL[] = {0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 4.9e-324, 1e308,
                                 -1e308, 1.7976931348623157e308, 1e-12, 1e12, 1e15, 1e16,
                                 2.5e-8, 0.5, 1e-4, 60.0, 3600.0, 138.9, 1000.0, 10.0};

/* A hostile double: raw bits, a special value, NaN or an infinity, or value scaled. */
static double hostile(double value)
{
    uint64_t bits;
    double x;
    switch (next_u64() % 8) {
    case 0:
        bits = next_u64();
        memcpy(&x, &bits, sizeof x);
        return x;
    case 1:
        return SPECIAL[next_u64() % (sizeof SPECIAL / sizeof SPECIAL[0])];
    case 2:
        return (next_u64() & 1) ? NAN : ((next_u64() & 1) ? INFINITY : -INFINITY);
    case 3:
        return -value;
    case 4:
        return value * pow(10.0, uniform(-12.0, 12.0));
    default:
        return value * uniform(0.5, 2.0);
    }
}

/* value, or (one time in `one_in`) a hostile double */
static double maybe(double value, int one_in)
{
    return next_u64() % (uint64_t)one_in == 0 ? hostile(value) : value;
}

static int finite_all(const double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

/* ------------------------------------------------------------------ bookkeeping */
#define N_FUNCS 27
static const char *NAMES[N_FUNCS] = {
    "torque_available", "lambert_w", "lambert_time", "phi", "sync_residual", "sync_time",
    "constants_valid", "motor_valid", "dopri_step", "hermite_zero", "theorem1", "theorem3",
    "theorem3_planned", "theorem3_within", "constants_of", "demand_of_accel",
    "accel_of_demand", "shift_verdict", "max_accel", "min_accel", "max_dtd", "min_dtd",
    "vehicle", "cform", "shift_blocked_by", "one_way_of", "idle_one_way_of"};
static unsigned long calls[N_FUNCS], bad[N_FUNCS], most[N_FUNCS], codes[N_FUNCS][8];
static char first[N_FUNCS][200];

static void tally(int f, unsigned long bound, int ok, const char *what)
{
    calls[f]++;
    if (gearsym_iterations > most[f]) {
        most[f] = gearsym_iterations;
    }
    if (gearsym_iterations > bound) {
        ok = 0;
        what = "iterations over the stated bound";
    }
    if (!ok) {
        if (!bad[f]) {
            snprintf(first[f], sizeof first[f], "call %lu: %s (%lu iterations)", calls[f],
                     what, gearsym_iterations);
        }
        bad[f]++;
    }
}

static void code(int f, int rc)
{
    if (rc >= -4 && rc <= 3) {
        codes[f][rc + 4]++;
    }
}

static int verdict_code(int rc)
{
    return rc == GEARSYM_FEASIBLE || rc == GEARSYM_INFEASIBLE || rc == GEARSYM_NO_VERDICT ||
           rc == GEARSYM_NOT_APPLICABLE || rc == GEARSYM_BAD_INPUT || rc == GEARSYM_NOT_DECIDED;
}

/* ------------------------------------------------------------------ valid cases */
static gearsym_vehicle paper_vehicle(void)
{
    gearsym_vehicle v;
    v.m = 6500.0; v.r_w = 0.3; v.A_f = 6.0; v.C_d = 0.7; v.C_r = 0.007; v.rho = 1.2;
    v.g = 9.81; v.alpha = 0.0;
    return v;
}

static gearsym_motor paper_motor(void)
{
    gearsym_motor m;
    m.P_max = 200e3; m.T_max = 450.0; m.w_max = 837.7580409572781;
    return m;
}

/* Constants of a built-in shift at perturbed (sometimes hostile) parameters; the dbt's 2:1
 * at the stiff dbt-derived values of issue 19 one time in four. Returns the theorem. */
static int some_constants(gearsym_constants *c, gearsym_motor *m, int hostile_one_in)
{
    *m = paper_motor();
    if (next_u64() % 2) {
        gearsym_dct_params p;
        gearsym_dct_default_params(&p);
        p.p_I_m = maybe(p.p_I_m * uniform(0.7, 1.4), hostile_one_in);
        p.p_I_out = maybe(p.p_I_out * uniform(0.7, 1.4), hostile_one_in);
        p.p_c_m = maybe(p.p_c_m * uniform(0.7, 1.4), hostile_one_in);
        p.p_c_o = maybe(p.p_c_o * uniform(0.7, 1.4), hostile_one_in);
        p.p_i1 = maybe(p.p_i1 * uniform(0.7, 1.4), hostile_one_in);
        p.p_i2 = maybe(p.p_i2 * uniform(0.7, 1.4), hostile_one_in);
        if (gearsym_dct_constants_of((gearsym_dct_shift)(next_u64() % 2), &p, c) != 0) {
            gearsym_dct_default_params(&p);
            gearsym_dct_constants_of(GEARSYM_DCT_SHIFT_2_1, &p, c);
        }
    } else {
        gearsym_dbt_params p;
        gearsym_dbt_default_params(&p);
        if (next_u64() % 4 == 0) { /* the stiff held-torque phase of issue 19 */
            p.p_I_m = 0.0178; p.p_I_r = 0.000436; p.p_c_o = 0.00716; p.p_beta1 = 0.0417;
            m->P_max = 5028.0; m->T_max = 9647.0;
        } else {
            p.p_I_m = maybe(p.p_I_m * uniform(0.7, 1.4), hostile_one_in);
            p.p_I_r = maybe(p.p_I_r * uniform(0.7, 1.4), hostile_one_in);
            p.p_I_s = maybe(p.p_I_s * uniform(0.7, 1.4), hostile_one_in);
            p.p_c_o = maybe(p.p_c_o * uniform(0.7, 1.4), hostile_one_in);
            p.p_beta1 = maybe(p.p_beta1 * uniform(0.7, 1.4), hostile_one_in);
            p.p_beta2 = maybe(p.p_beta2 * uniform(0.7, 1.4), hostile_one_in);
        }
        if (gearsym_dbt_constants_of((gearsym_dbt_shift)(next_u64() % 2), &p, c) != 0) {
            gearsym_dbt_default_params(&p);
            gearsym_dbt_constants_of(GEARSYM_DBT_SHIFT_2_1, &p, c);
        }
    }
    return c->r_A < c->r_B ? GEARSYM_THEOREM_3 : GEARSYM_THEOREM_1;
}

/* A constant made hostile one time in `one_in`, the struct's fields by name. */
static void spoil_constants(gearsym_constants *c, int one_in)
{
    double *f[19];
    int i;
    f[0] = &c->C1; f[1] = &c->C2; f[2] = &c->C3; f[3] = &c->C4; f[4] = &c->C5;
    f[5] = &c->C6; f[6] = &c->C7; f[7] = &c->C8; f[8] = &c->I_in; f[9] = &c->I_out;
    f[10] = &c->d11; f[11] = &c->d12; f[12] = &c->d21; f[13] = &c->d22; f[14] = &c->F;
    f[15] = &c->r_A; f[16] = &c->r_B; f[17] = &c->k_A; f[18] = &c->k_B;
    for (i = 0; i < 19; ++i) {
        *f[i] = maybe(*f[i], one_in * 19);
    }
}

static void spoil_motor(gearsym_motor *m, int one_in)
{
    m->P_max = maybe(m->P_max * uniform(0.3, 1.5), one_in);
    m->T_max = maybe(m->T_max * uniform(0.3, 1.5), one_in);
    m->w_max = maybe(m->w_max * uniform(0.5, 1.5), one_in);
}

static void spoil_vehicle(gearsym_vehicle *v, int one_in)
{
    v->m = maybe(v->m * uniform(0.2, 2.0), one_in);
    v->r_w = maybe(v->r_w, one_in);
    v->A_f = maybe(v->A_f, one_in);
    v->C_d = maybe(v->C_d, one_in);
    v->C_r = maybe(v->C_r, one_in);
    v->rho = maybe(v->rho, one_in);
    v->g = maybe(v->g, one_in);
    v->alpha = maybe(v->alpha, one_in);
}

/* What the headers say is valid, written here from them. */
static int in(double x, double lo, double hi) { return x >= lo && x <= hi; }

static int motor_ok(const gearsym_motor *m)
{
    return (in(m->P_max, 1.0, 1e8) || m->P_max == INFINITY) && in(m->T_max, 0.01, 1e6) &&
           (in(m->w_max, 0.1, 1.1e5) || m->w_max == INFINITY);
}

static int vehicle_ok(const gearsym_vehicle *v)
{
    return in(v->m, 1.0, 1e6) && in(v->r_w, 0.01, 5.0) && in(v->A_f, 0.0, 100.0) &&
           in(v->C_d, 0.0, 5.0) && in(v->C_r, 0.0, 1.0) && in(v->rho, 0.0, 10.0) &&
           in(v->g, 0.0, 100.0) && in(v->alpha, -1.5, 1.5);
}

static int scenario_ok(double w, double a, double T)
{
    return in(w, -1e7, 1e7) && in(a, -1e7, 1e7) && in(T, -1e10, 1e10);
}

static double rhs_linear(const void *law, double t, double w)
{
    const double *k = (const double *)law;
    return k[0] + k[1] * w + k[2] * t;
}

/* ------------------------------------------------------------------ the calls */
static void one_round(int searches)
{
    gearsym_constants c;
    gearsym_motor m;
    gearsym_vehicle veh = paper_vehicle();
    gearsym_shift_case s;
    gearsym_theorem3_plan plan;
    double x, y, z, out[18], f[4];
    int rc, theorem, cv, mv;
    const int hostile_one_in = 1 + (int)(next_u64() % 6);

    theorem = some_constants(&c, &m, hostile_one_in * 3);
    spoil_constants(&c, hostile_one_in);
    spoil_motor(&m, hostile_one_in);
    cv = gearsym_constants_valid(&c);
    mv = gearsym_motor_valid(&m);

    gearsym_iterations = 0;
    tally(6, 0, cv == gearsym_constants_valid(&c), "constants_valid not a function");
    gearsym_iterations = 0;
    tally(7, 0, mv == motor_ok(&m), "motor_valid disagrees with the header's ranges");

    x = maybe(uniform(-100.0, 1500.0), 4);
    gearsym_iterations = 0;
    y = gearsym_torque_available(&m, x);
    tally(0, 0, mv && !isnan(x) ? (y >= 0.0 && y <= m.T_max) : isnan(y),
          "torque_available outside [0, T_max] or a number from an invalid motor");

    x = hostile(uniform(-0.4, 50.0));
    gearsym_iterations = 0;
    y = gearsym_lambert_w(x, (int)(next_u64() % 3) - 1);
    tally(1, GEARSYM_LAMBERT_W_MAX_ITERATIONS, isfinite(x) || isnan(y) || isinf(y),
          "lambert_w of a non-finite z is finite");

    f[0] = hostile(-1.0); f[1] = hostile(20.0); f[2] = hostile(5.0); f[3] = hostile(2.0);
    gearsym_iterations = 0;
    y = gearsym_lambert_time(f[0], f[1], f[2], f[3]);
    tally(2, GEARSYM_LAMBERT_TIME_MAX_ITERATIONS, y == -1.0 || (isfinite(y) && y > 0.0),
          "lambert_time neither -1 nor a finite t > 0");

    x = hostile(0.5);
    gearsym_iterations = 0;
    y = gearsym_phi1(x) + gearsym_phi2(x);
    tally(3, 0, 1, "");

    gearsym_iterations = 0;
    y = gearsym_sync_residual(next_u64() % 16 ? f : NULL, hostile(1.0), &z);
    tally(4, 0, 1, "");

    gearsym_iterations = 0;
    y = gearsym_sync_time(f[0], f[1], f[2], f[3]);
    tally(5, GEARSYM_SYNC_TIME_MAX_ITERATIONS,
          (y == -1.0 || (isfinite(y) && y > 0.0)) && (finite_all(f, 4) || y == -1.0),
          "sync_time neither -1 nor a finite t > 0, or a time from non-finite coefficients");

    {
        double law[3] = {hostile(1.0), hostile(-2.0), hostile(0.5)}, w1, d1;
        const double h = maybe(1e-3, 4), w0 = maybe(1.0, 4);
        const double d0 = rhs_linear(law, 0.0, w0);
        gearsym_iterations = 0;
        y = gearsym_dopri_step(rhs_linear, law, 0.0, w0, d0, h, 1e-10, 1e-9, &w1, &d1);
        tally(8, 1, isfinite(h) && isfinite(w0) && isfinite(d0) ? 1 : isnan(y),
              "dopri_step accepted a non-finite argument");
        gearsym_iterations = 0;
        y = gearsym_hermite_zero(-hostile(1.0), hostile(1.0), hostile(1.0), hostile(1.0),
                                 hostile(1e-3));
        tally(9, 4, isnan(y) || (y >= 0.0 && y <= 1.0), "hermite_zero outside [0, 1]");
    }

    {   /* Theorem 1 and 3 on a scenario, sometimes hostile */
        const double v = uniform(0.0, 40.0), a = uniform(-3.0, 3.5);
        const double w_out0 = maybe(c.F * v / veh.r_w, hostile_one_in);
        const double a_out = maybe(c.F * a / veh.r_w, hostile_one_in);
        const double T_o = maybe(gearsym_vehicle_output_torque(&veh, v, a), hostile_one_in);
        const double t_tr = maybe(0.2, hostile_one_in);
        const int valid = cv && mv && scenario_ok(w_out0, a_out, T_o);
        double P_req, P_lim, t_s;
        long steps = (long)(next_u64() % (2 * GEARSYM_MAX_STEPS));
        gearsym_iterations = 0;
        rc = gearsym_theorem1(&c, &m, w_out0, a_out, T_o, t_tr, &P_req, &P_lim);
        code(10, rc);
        tally(10, GEARSYM_THEOREM1_MAX_ITERATIONS,
              verdict_code(rc) && rc != GEARSYM_NOT_APPLICABLE && rc != GEARSYM_NOT_DECIDED &&
                  (valid && in(t_tr, 1e-4, 60.0) ? 1 : rc == GEARSYM_BAD_INPUT) &&
                  (rc != GEARSYM_FEASIBLE || isfinite(P_req)),
              "theorem1: a verdict from invalid input, or FEASIBLE with a non-finite power");
        gearsym_iterations = 0;
        rc = gearsym_theorem3(&c, &m, w_out0, a_out, T_o, &t_s);
        code(11, rc);
        tally(11, GEARSYM_THEOREM3_MAX_ITERATIONS,
              verdict_code(rc) && (valid || rc == GEARSYM_BAD_INPUT) &&
                  (rc != GEARSYM_FEASIBLE || (isfinite(t_s) && t_s > 0.0)),
              "theorem3: a verdict from invalid input, or FEASIBLE without a finite t_s > 0");
        gearsym_iterations = 0;
        rc = gearsym_theorem3_prepare(&c, &m, &plan);
        tally(12, 0, (cv && mv) || rc == GEARSYM_BAD_INPUT, "prepare accepted invalid input");
        gearsym_iterations = 0;
        rc = gearsym_theorem3_planned(&plan, w_out0, a_out, T_o, &t_s);
        code(12, rc);
        tally(12, GEARSYM_THEOREM3_MAX_ITERATIONS,
              verdict_code(rc) && (valid || rc == GEARSYM_BAD_INPUT) &&
                  (rc != GEARSYM_FEASIBLE || (isfinite(t_s) && t_s > 0.0)),
              "theorem3_planned: a verdict from invalid input");
        gearsym_iterations = 0;
        rc = gearsym_theorem3_within(&c, &m, w_out0, a_out, T_o, &steps, &t_s);
        code(13, rc);
        tally(13, GEARSYM_THEOREM3_MAX_ITERATIONS,
              verdict_code(rc) && (valid || rc == GEARSYM_BAD_INPUT) && steps >= 0,
              "theorem3_within: a verdict from invalid input, or a budget overdrawn");
        {   /* the same with a max_sync_time: > 0 (+INFINITY: none), else BAD_INPUT */
            const double max_sync = maybe(uniform(0.1, 5.0), hostile_one_in);
            steps = (long)(next_u64() % (2 * GEARSYM_MAX_STEPS));
            gearsym_iterations = 0;
            rc = gearsym_theorem3_max_sync_within(&c, &m, w_out0, a_out, T_o, max_sync, &steps,
                                                  &t_s);
            code(13, rc);
            tally(13, GEARSYM_THEOREM3_MAX_ITERATIONS,
                  verdict_code(rc) && ((valid && max_sync > 0.0) || rc == GEARSYM_BAD_INPUT) &&
                      steps >= 0 && (rc != GEARSYM_FEASIBLE || t_s <= max_sync),
                  "theorem3_max_sync_within: a verdict from invalid input, a budget overdrawn, "
                  "or FEASIBLE slower than max_sync_time");
        }
    }

    {   /* an architecture's constants_of at hostile parameters */
        gearsym_dbt_params p;
        gearsym_constants k;
        gearsym_dbt_default_params(&p);
        p.p_I_m = maybe(p.p_I_m, hostile_one_in);
        p.p_I_out = maybe(p.p_I_out, hostile_one_in);
        p.p_I_r = maybe(p.p_I_r, hostile_one_in);
        p.p_I_s = maybe(p.p_I_s, hostile_one_in);
        p.p_c_m = maybe(p.p_c_m, hostile_one_in);
        p.p_c_o = maybe(p.p_c_o, hostile_one_in);
        p.p_beta1 = maybe(p.p_beta1, hostile_one_in);
        p.p_beta2 = maybe(p.p_beta2, hostile_one_in);
        p.p_I_F = maybe(p.p_I_F, hostile_one_in);
        gearsym_iterations = 0;
        rc = gearsym_dbt_constants_of((gearsym_dbt_shift)(next_u64() % 3), &p, &k);
        {
            const double all[9] = {p.p_I_m, p.p_I_out, p.p_I_r, p.p_I_s, p.p_c_m, p.p_c_o,
                                   p.p_beta1, p.p_beta2, p.p_I_F};
            tally(14, 0, (rc == 0 && gearsym_constants_valid(&k) && finite_all(all, 9)) ||
                             rc == -1 || rc == GEARSYM_BAD_INPUT,
                  "constants_of filled invalid constants, or from non-finite parameters");
        }
        {   /* its one_way_of at any enum value: 0 to 3 for a shift, -1 for none */
            const int e = (int)(next_u64() % 5) - 1;
            gearsym_iterations = 0;
            rc = gearsym_dbt_one_way_of((gearsym_dbt_shift)e);
            tally(25, 0, e >= 0 && e < GEARSYM_DBT_N_SHIFTS ? rc >= 0 && rc <= 3 : rc == -1,
                  "one_way_of: a code outside its header's");
        }
        {   /* its idle_one_way_of (the dbt engages no one-way element in neither gear: 0) */
            const int e = (int)(next_u64() % 5) - 1;
            const double all[9] = {p.p_I_m, p.p_I_out, p.p_I_r, p.p_I_s, p.p_c_m, p.p_c_o,
                                   p.p_beta1, p.p_beta2, p.p_I_F};
            const int given = next_u64() % 20 != 0;
            gearsym_iterations = 0;
            rc = gearsym_dbt_idle_one_way_of((gearsym_dbt_shift)e, given ? &p : NULL);
            code(26, rc);
            tally(26, 0, !given || !finite_all(all, 9) ? rc == GEARSYM_BAD_INPUT :
                             e >= 0 && e < GEARSYM_DBT_N_SHIFTS ? rc == 0 : rc == -1,
                  "idle_one_way_of: a code outside its header's");
        }
    }

    {   /* the vehicle and the C-form: arithmetic, no iteration, nothing out of bounds */
        gearsym_vehicle hv = veh;
        spoil_vehicle(&hv, 2);
        gearsym_iterations = 0;
        y = gearsym_vehicle_road_load(&hv, hostile(20.0));
        gearsym_vehicle_road_load_polynomial(&hv, out);
        y += gearsym_vehicle_output_torque(&hv, hostile(20.0), hostile(1.0));
        gearsym_vehicle_output_torque_affine(&hv, hostile(20.0), out);
        tally(22, 0, 1, "");
        gearsym_iterations = 0;
        gearsym_cform_stuck_A(&c, hostile(100.0), hostile(1.0), hostile(500.0), out);
        gearsym_cform_stuck_B_affine(&c, out);
        gearsym_cform_theorem1(&c, hostile(100.0), hostile(1.0), hostile(500.0), out);
        gearsym_cform_residuals_affine(&c, out);
        tally(23, 0, 1, "");
    }

    /* the boundary: a case from these constants, sometimes hostile */
    spoil_vehicle(&veh, hostile_one_in * 4);
    s.c = &c;
    s.motor = &m;
    s.veh = &veh;
    s.theorem = next_u64() % 50 ? theorem : (int)(next_u64() % 5);
    s.one_way = next_u64() % 50 ? (int)(next_u64() % 16) : (int)(next_u64() % 25) - 4;
    s.t_tr = maybe(0.2, hostile_one_in * 2);
    s.max_sync_time = next_u64() % 2 ? INFINITY : maybe(2.0, hostile_one_in * 2);
    {
        const int case_ok = cv && mv && vehicle_ok(&veh) &&
                            (s.theorem == 1 || s.theorem == 3) && s.one_way >= 0 &&
                            s.one_way <= 15 && in(s.t_tr, 1e-4, 60.0) &&
                            (in(s.max_sync_time, 1e-4, 3600.0) || s.max_sync_time == INFINITY);
        const double v = maybe(uniform(0.0, 40.0), hostile_one_in);
        const double a = maybe(uniform(-3.0, 3.5), hostile_one_in);
        const double d = maybe(uniform(-1.0, 1.0), hostile_one_in);
        const int point_ok = case_ok && in(v, 0.0, 500.0 / 3.6);
        gearsym_iterations = 0;
        y = gearsym_demand_of_accel(&c, &m, &veh, v, a);
        tally(15, 0, cv && mv && vehicle_ok(&veh) && in(v, 0.0, 500.0 / 3.6) &&
                         in(a, -1000.0, 1000.0) ? 1 : isnan(y),
              "demand_of_accel: a number from invalid input");
        gearsym_iterations = 0;
        y = gearsym_accel_of_demand(&c, &m, &veh, v, d);
        tally(16, 0, cv && mv && vehicle_ok(&veh) && in(v, 0.0, 500.0 / 3.6) &&
                         in(d, -10.0, 10.0) ? 1 : isnan(y),
              "accel_of_demand: a number from invalid input");
        gearsym_iterations = 0;
        rc = gearsym_shift_verdict(&s, v, a);
        code(17, rc);
        tally(17, GEARSYM_SHIFT_VERDICT_MAX_ITERATIONS,
              verdict_code(rc) &&
                  (point_ok && in(a, -1000.0, 1000.0) ? 1 : rc == GEARSYM_BAD_INPUT),
              "shift_verdict: a verdict from invalid input");
        {   /* check's overrides: no iteration; a blocked shift is not feasible */
            const int verdict = rc;
            gearsym_iterations = 0;
            rc = gearsym_shift_blocked_by(&s, v, a);
            code(24, rc);
            tally(24, 0,
                  (rc == GEARSYM_BAD_INPUT || (rc >= GEARSYM_BLOCKED_NONE &&
                                               rc <= GEARSYM_BLOCKED_IDLE_ONE_WAY_LOCKS)) &&
                      (point_ok && in(a, -1000.0, 1000.0) ? 1 : rc == GEARSYM_BAD_INPUT) &&
                      (rc <= GEARSYM_BLOCKED_NONE || verdict == GEARSYM_INFEASIBLE ||
                       verdict == GEARSYM_BAD_INPUT),
                  "shift_blocked_by: a code from invalid input, or blocked yet a verdict but "
                  "infeasible");
        }
        if (searches) {
            static const int which[4] = {18, 19, 20, 21};
            const int k = (int)(next_u64() % 4), dtd = k >= 2;
            double lo = dtd ? maybe(-1.0, hostile_one_in) : maybe(-2.5, hostile_one_in);
            double hi = dtd ? maybe(1.0, hostile_one_in) : maybe(3.0, hostile_one_in);
            const double tol = maybe(1e-5, hostile_one_in);
            const double lim = dtd ? 10.0 : 1000.0;
            int ok;
            if (next_u64() % 8 == 0) { /* a one-point range */
                hi = lo;
            }
            gearsym_iterations = 0;
            switch (k) {
            case 0: rc = gearsym_max_accel(&s, v, lo, hi, tol, &x); break;
            case 1: rc = gearsym_min_accel(&s, v, lo, hi, tol, &x); break;
            case 2: rc = gearsym_max_dtd(&s, v, lo, hi, tol, &x); break;
            default: rc = gearsym_min_dtd(&s, v, lo, hi, tol, &x); break;
            }
            code(which[k], rc);
            ok = point_ok && in(lo, -lim, lim) && in(hi, -lim, lim) && lo <= hi && tol > 0.0 &&
                 isfinite(tol);
            tally(which[k], GEARSYM_SEARCH_MAX_ITERATIONS,
                  (rc == GEARSYM_BOUNDARY_FOUND && x >= lo && x <= hi) ||
                      (rc == GEARSYM_BOUNDARY_AT_END && x == (k % 2 == 0 ? hi : lo)) ||
                      ((rc == GEARSYM_BOUNDARY_NONE || rc == GEARSYM_NOT_DECIDED ||
                        rc == GEARSYM_BAD_INPUT) && isnan(x)),
                  "a search's answer outside [lo, hi], or not the documented one");
            if (!ok && rc != GEARSYM_BAD_INPUT) {
                tally(which[k], 0, 0, "a search answered invalid input");
            }
        }
    }
}

int main(void)
{
    unsigned long seed, rounds, searches_one_in, i;
    int f;
    if (scanf("%lu %lu %lu", &seed, &rounds, &searches_one_in) != 3) {
        return 1;
    }
    state = seed;
    for (i = 0; i < rounds; ++i) {
        one_round(i % searches_one_in == 0);
    }
    for (f = 0; f < N_FUNCS; ++f) {
        int k;
        printf("%s %lu %lu %lu", NAMES[f], calls[f], bad[f], most[f]);
        for (k = 0; k < 8; ++k) {
            printf(" %lu", codes[f][k]);
        }
        printf(" |%s\n", first[f]);
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("c_fuzz")
    src = tmp / "fuzz.c"
    src.write_text(HARNESS, encoding="utf-8")
    exe = tmp / "fuzz"
    r = subprocess.run([CC, *FLAGS, *SANITIZE, "-I", str(CDIR), str(src),
                        *map(str, SOURCES), "-o", str(exe), "-lm"],
                       capture_output=True, text=True, timeout=300)
    if r.returncode != 0 and "sanitize" in r.stderr and "unrecognized" in r.stderr:
        pytest.skip("the C compiler has no AddressSanitizer/UBSan")
    assert r.returncode == 0, f"compile failed:\n{r.stderr}"
    return exe


def fuzz(exe: Path, seed: int, rounds: int, searches_one_in: int) -> dict[str, dict]:
    """Run the harness; {function: {calls, bad, most, codes, first}}. A sanitizer report
    fails here (non-zero exit, its report in the message)."""
    env = {"ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1", "PATH": "/usr/bin:/bin"}
    r = subprocess.run([str(exe)], input=f"{seed} {rounds} {searches_one_in}\n",
                       capture_output=True, text=True, timeout=3000, env=env)
    assert r.returncode == 0, f"sanitizer or harness failure:\n{r.stderr[-4000:]}"
    out = {}
    for line in r.stdout.splitlines():
        head, _, first = line.partition("|")
        name, calls, bad, most, *codes = head.split()
        out[name] = {"calls": int(calls), "bad": int(bad), "most": int(most),
                     "codes": dict(zip(range(-4, 4), map(int, codes))), "first": first}
    return out


def assert_clean(res: dict[str, dict]) -> None:
    broken = {k: f"{v['bad']} of {v['calls']}: {v['first']}" for k, v in res.items()
              if v["bad"]}
    assert not broken, broken
    assert all(v["calls"] > 0 for v in res.values()), res


def test_fuzz_every_entry_point_under_the_sanitizers(fuzzer):
    """A few thousand calls (make test): no sanitizer report, every rule of the headers
    kept, every call within its stated iteration bound; and not vacuous: each verdict
    function answers with verdicts as well as BAD_INPUT, the searches find boundaries, and
    the stiff dbt-derived case is NOT_DECIDED (the step budget spent), not a minute's work."""
    res = fuzz(fuzzer, seed=20261217, rounds=1000, searches_one_in=6)
    assert_clean(res)
    for name in ("theorem1", "theorem3", "shift_verdict"):
        c = res[name]["codes"]
        assert c[-3] > 0 and c[0] + c[1] > 0, (name, c)
    c = res["idle_one_way_of"]["codes"]  # none, an unknown shift, BAD_INPUT
    assert c[0] > 0 and c[-1] > 0 and c[-3] > 0, c
    c = res["shift_blocked_by"]["codes"]  # none, a lock (the random one_way flags), BAD_INPUT
    assert c[0] > 0 and c[1] + c[2] > 0 and c[-3] > 0, c
    assert res["theorem3"]["codes"][-4] > 0  # the stiff held-torque phase: not decided
    assert res["theorem3"]["most"] > 20_000 - 100  # ... after the whole budget
    found = sum(res[k]["codes"][1] for k in ("max_accel", "min_accel", "max_dtd", "min_dtd"))
    assert found > 0


@pytest.mark.full
def test_fuzz_every_entry_point_10e5_calls(fuzzer):
    """The issue's 10^5 calls (each entry point; the searches one round in four)."""
    res = fuzz(fuzzer, seed=19, rounds=100_000, searches_one_in=4)
    assert_clean(res)


def test_the_compiler_has_the_sanitizers():
    """Not silently skipped where gcc or clang is there: both ship ASan and UBSan."""
    if shutil.which("gcc") or shutil.which("clang"):
        r = subprocess.run([CC, "-fsanitize=address,undefined", "-x", "c", "-", "-o",
                            "/dev/null"], input="int main(void){return 0;}",
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
