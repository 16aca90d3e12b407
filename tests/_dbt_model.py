"""The dbt typed in from dbt.toml, with the paper's vehicle and motor: the independent model
of the dbt's shifts (Eq:DBTEOM1-Eq:DBTc2 reduced to the coordinates (w_m, w_out) by Lagrange's
equations, as in tests/test_ocp.py), Definition 1's load and the friction law Eq:T1 (a
slipping brake's torque opposes its shaft's motion). Gear 1: ring (B1) held; gear 2: sun (B2)
held."""

from __future__ import annotations

import math

import numpy as np

I_m, I_out, I_r, I_s, c_m, c_o, beta1, beta2, I_F = 0.3, 0.05, 0.03, 0.03, 0.02, 0.04, 2.0, \
    4.0, 7.2
m, r_w, A_f, C_d, C_r, rho, g = 6500.0, 0.3, 6.0, 0.7, 0.007, 1.2, 9.81
P_max, T_max, w_max = 200e3, 450.0, 8000 * 2 * math.pi / 60


def speeds(w_m: float, w_o: float) -> tuple[float, float]:
    """(ring, sun) from Willis' equation of each set (carrier 1 the input, 2 the output)."""
    w_r = ((1 + beta1) * w_m - (1 + beta2) * w_o) / (beta1 - beta2)
    return w_r, (1 + beta1) * w_m - beta1 * w_r


J = np.array([[1.0, 0.0], [0.0, 1.0], [speeds(1.0, 0.0)[0], speeds(0.0, 1.0)[0]],
              [speeds(1.0, 0.0)[1], speeds(0.0, 1.0)[1]]])
M = J.T @ np.diag([I_m, I_out, I_r, I_s]) @ J
GEAR_1 = -speeds(0.0, 1.0)[0] / speeds(1.0, 0.0)[0]  # w_m / w_out with the ring at rest
GEAR_2 = -speeds(0.0, 1.0)[1] / speeds(1.0, 0.0)[1]  # with the sun at rest


def accels(w_m, w_o, T_m, T_ring, T_sun, T_o) -> np.ndarray:
    """(w_m', w_out') of the four-body dbt (Lagrange on (w_m, w_out))."""
    tau = np.array([T_m - c_m * w_m, -c_o * w_o - T_o / I_F, T_ring, T_sun])
    return np.linalg.solve(M, J.T @ tau)


def load(v_kmh: float, a: float) -> tuple[float, float, float]:
    """(w_out0, w_out', T_o) of Definition 1 on the output shaft (final drive I_F)."""
    v = v_kmh / 3.6
    T_o = m * a * r_w + r_w * (0.5 * rho * C_d * A_f * v * v + C_r * m * g)
    return v / r_w * I_F, a / r_w * I_F, T_o


def torque_for(w, w_o, a_o, T_o, fixed: dict, free: str) -> float:
    """The torque ``free`` (T_m, T_ring or T_sun) that makes w_out' = a_o (it is affine)."""
    base = {"T_m": 0.0, "T_ring": 0.0, "T_sun": 0.0, **fixed}
    f0 = accels(w, w_o, T_o=T_o, **base)[1]
    f1 = accels(w, w_o, T_o=T_o, **{**base, free: 1.0})[1]
    return (a_o - f0) / (f1 - f0)


def rigid_motor_torque(w_o, a_o, T_o, ratio: float, brake: str) -> float:
    """The motor torque of the rigid gear (``brake`` T_ring or T_sun locked, w_m = ratio w_o)
    on Definition 1's trajectory: both equations for (T_m, the brake's reaction)."""
    w = ratio * w_o
    b0 = accels(w, w_o, 0.0, 0.0, 0.0, T_o)
    A = np.column_stack([accels(w, w_o, 1.0, 0.0, 0.0, T_o) - b0,
                         accels(w, w_o, 0.0, *((1.0, 0.0) if brake == "T_ring" else (0.0, 1.0)),
                                T_o) - b0])
    return float(np.linalg.solve(A, np.array([ratio * a_o, a_o]) - b0)[0])
