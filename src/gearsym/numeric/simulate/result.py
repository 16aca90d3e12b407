"""The sampled trajectory of one simulated shift, and its sampling from the integration's
segments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import N_STATE, QUADRATURES, Model


@dataclass(frozen=True)
class Switch:
    """One mode change of one element."""

    t: float
    element: str  # "A" or "B"
    old: str
    new: str
    reason: str  # "capacity exceeded", "reaction negative", "slip zero: stick", ...


@dataclass(frozen=True, eq=False)
class SimResult:
    """Sampled trajectory of one simulated shift (SI units).

    Samples lie on a uniform grid of step ``dt`` plus both ends of every integration segment,
    so a time where the model switches (an element changes mode, an input breakpoint) appears
    twice: first with the values just before, then just after. Integrals over the samples
    with the trapezoidal rule therefore treat the jumps exactly.

    ``w_in``, ``w_out``, ``w_v`` rad/s; ``twist`` = theta_out/F - theta_v, rad; ``v`` m/s;
    ``T_A``, ``T_B`` element torques, ``T_m`` applied and ``T_m_command`` commanded motor
    torque, ``T_avail`` the motor limit, ``T_s`` shaft torque at the wheel, ``T_v`` road load
    (N m); ``slip_A``, ``slip_B`` rad/s; ``accel`` vehicle acceleration m/s^2, ``jerk``
    m/s^3; ``modes`` (n, 2) strings (columns A, B); ``clipped`` bool; cumulative energies
    ``E_motor`` (motor work), ``E_damping`` (all viscous losses, transmission and driveline),
    ``E_clutch_A``, ``E_clutch_B`` (integral of |T slip|), ``E_road`` (road-load work), J.
    """

    t: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    twist: np.ndarray
    w_v: np.ndarray
    v: np.ndarray
    T_A: np.ndarray
    T_B: np.ndarray
    T_m: np.ndarray
    T_m_command: np.ndarray
    T_avail: np.ndarray
    clipped: np.ndarray
    T_s: np.ndarray
    T_v: np.ndarray
    slip_A: np.ndarray
    slip_B: np.ndarray
    accel: np.ndarray
    jerk: np.ndarray
    modes: np.ndarray
    E_motor: np.ndarray
    E_damping: np.ndarray
    E_clutch_A: np.ndarray
    E_clutch_B: np.ndarray
    E_road: np.ndarray
    switches: tuple[Switch, ...]
    I_v: float
    r_w: float
    F: float
    k: float
    d: float

    @property
    def m(self) -> float:
        return self.I_v / self.r_w ** 2


def sample(model: Model, segments, grid, switches) -> SimResult:
    """The result on ``grid`` plus both ends of every segment (t_start, t_stop, dense
    solution, modes, input window)."""
    rows = []
    for ta, tb, dense, modes, window in segments:
        model.window = window
        inner = grid[(grid > ta) & (grid < tb)]
        ts = np.concatenate(([ta], inner, [tb]))
        ys = dense(ts).T
        for tt, y in zip(ts, ys):
            rows.append((float(tt), y, model.evaluate(float(tt), y, modes), modes))
    n = len(rows)
    t = np.array([r[0] for r in rows])
    Y = np.array([r[1] for r in rows]).reshape(n, -1)

    def col(key):
        return np.array([r[2][key] for r in rows], dtype=float)

    T_m, T_cmd = col("T_m"), col("T_cmd")
    return SimResult(
        t=t, w_in=Y[:, 0], w_out=Y[:, 1], twist=Y[:, 2], w_v=Y[:, 3], v=col("v"),
        T_A=col("T_A"), T_B=col("T_B"), T_m=T_m, T_m_command=T_cmd, T_avail=col("T_avail"),
        clipped=T_m != T_cmd, T_s=col("T_s"), T_v=col("T_v"), slip_A=col("slip_A"),
        slip_B=col("slip_B"), accel=model.veh.r_w * col("dw_v"),
        jerk=np.array([model.jerk(r[2]) for r in rows]),
        modes=np.array([(r[3]["A"], r[3]["B"]) for r in rows], dtype="<U5").reshape(n, 2),
        **{name: Y[:, N_STATE + i] for i, name in enumerate(QUADRATURES)},
        switches=tuple(switches), I_v=model.I_v, r_w=model.veh.r_w, F=model.F,
        k=model.veh.k, d=model.veh.d)
