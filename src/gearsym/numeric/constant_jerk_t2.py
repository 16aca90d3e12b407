"""Theorem 2 (friction upshift, Eq:Th2E1-Eq:Th2T2) under a constant jerk ``a_r(t) = a_0 + j t``
on a stiff, uncoupled model (``C5 = 0``: the motor torque does not enter the output equation,
the paper's dual-clutch case): batched, no closed form (the speed phase at
``T_m = T_avail(w_in)`` is nonlinear even without jerk).

For a level J (``j = -J``), the speed phase (on-coming element open, ``open_B``) and the
transfer linear over ``t_tr`` (``T_A`` from its value at ``t_1`` to 0, the C-form's
``transfer``, the motor held at its speed limit where it reaches it) are integrated by RK4,
the transfer for every start ``t_1`` of a grid at once
(vectorised over the candidates); the output follows ``generated/cform.py: jerk_output``.
Theorem 2's condition at J: some ``t_1`` with ``w_in(t_1) <= w_max``, the off-going element
still carrying torque in its slip's direction up to ``t_1`` (where it releases first, no
transfer is needed), the slip ``>= 0`` all through the transfer (``Delta_S >= 0``) and gear
B carrying the (lowered) demand at its end, as the verdict checks. The
least J is found by bisection. Necessary and sufficient for the paper's strategy with a linear
transfer (its proof's argument, that ``T_m = T_avail`` is the fastest way to a high
``Delta_M``, does not use the output's shape).
"""

from __future__ import annotations

import numpy as np

from ..generated import cform
from .adapters import affine, call
from .constant_jerk import HORIZON_S, ConstantJerk, gear_b_carries, least_true, rates
from .ode import rk4
from .types import DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift
from .vehicle import Vehicle

STEP_S = 5e-3  # RK4 step of the speed phase (the grid of t_1), s
TRANSFER_STEPS = 100
J_MAX = 100.0  # m/s^3: the largest level searched


class _Model:
    """The affine right-hand sides (exact gains from SymPy, ``cform.*_affine``)."""

    def __init__(self, sh: Shift, sc: Scenario, motor: Motor, ju: float, Tu: float):
        self.sh, self.sc, self.motor, self.ju, self.Tu = sh, sc, motor, ju, Tu
        state = ("w_in", "w_out", "dw_out", "T_m", "T_o")
        self.open = {o: affine(cform.open_B, sh.consts, o, state) for o in ("dw_in", "T_A")}
        self.tr = affine(cform.transfer, sh.consts, "dw_in", (*state, "T_A"))
        self.sign = np.sign(sh.consts["k_A"])

    def output(self, t, J):
        return call(cform.jerk_output, {
            "w_out0": self.sc.w_out0, "a_out": self.sc.a_out, "j_out": -J * self.ju,
            "T_o": self.sc.T_o, "dT_o": -J * self.Tu, "t": t})

    def _x(self, w, t, J):
        o = self.output(t, J)
        return (w, o["w_out"], o["dw_out"], self.motor.T_avail(w), o["T_o"])

    def speed_phase(self, J: float, n: int, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``(t, w_in)`` of the speed phase on n RK4 steps of h (the output's part of the
        affine right-hand side evaluated once, at the half steps)."""
        off, (g_w, g_wo, g_dwo, g_T, g_To) = self.open["dw_in"]
        o = self.output(np.arange(2 * n + 1) * (h / 2), J)
        q = off + g_wo * o["w_out"] + g_dwo * o["dw_out"] + g_To * o["T_o"]
        T_avail = self.motor.T_avail
        w = np.empty(n + 1)
        w[0] = x = self.sh.consts["r_A"] * self.sc.w_out0
        for i in range(n):
            q0, q1, q2 = q[2 * i], q[2 * i + 1], q[2 * i + 2]
            k1 = q0 + g_w * x + g_T * T_avail(x)
            y = x + h / 2 * k1
            k2 = q1 + g_w * y + g_T * T_avail(y)
            y = x + h / 2 * k2
            k3 = q1 + g_w * y + g_T * T_avail(y)
            y = x + h * k3
            k4 = q2 + g_w * y + g_T * T_avail(y)
            w[i + 1] = x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return np.arange(n + 1) * h, w

    def off_going(self, w, t, J):
        off, g = self.open["T_A"]
        return off + sum(gi * xi for gi, xi in zip(g, self._x(w, t, J)))

    def transfer(self, w, t, J, T_A):
        off, g = self.tr
        return off + sum(gi * xi for gi, xi in zip(g, (*self._x(w, t, J), T_A)))


def best_delta_s(m: _Model, J: float, t_tr: float, horizon: float) -> tuple[float, float]:
    """``(max over admissible t_1 of the least slip over the transfer, that t_1)``, rad/s
    (-inf where no t_1 is admissible)."""
    r_A, motor = m.sh.consts["r_A"], m.motor
    t, w = m.speed_phase(J, int(round(horizon / STEP_S)), STEP_S)
    n = len(t) - 1
    carries = m.sign * m.off_going(w, t, J) > 0
    released = int(np.argmin(carries)) if not carries.all() else n + 1
    ok = (np.arange(n + 1) < released) & (w <= motor.w_max)
    def carries(t_end):
        return gear_b_carries(m.sh, m.sc, motor, (m.ju, m.Tu), -J, t_end)

    if released <= n and w[released] - r_A * m.output(t[released], J)["w_out"] >= 0 \
            and w[released] <= motor.w_max and carries(t[released]):
        return np.inf, float(t[released])  # T_A reaches 0 while slipping: nothing to hand over
    ok &= carries(t + t_tr)  # the verdict's gear-B check at the end of the transfer
    idx = np.flatnonzero(ok)
    if not len(idx):
        return -np.inf, float("nan")
    T0 = m.off_going(w[idx], t[idx], J)
    ws, ts = w[idx].copy(), t[idx].copy()
    h = t_tr / TRANSFER_STEPS
    least = ws - r_A * m.output(ts, J)["w_out"]
    t1 = t[idx]

    def f(s, x):
        dw = m.transfer(x, s, J, T0 * (1 - (s - t1) / t_tr))
        # the motor held at its speed limit (its torque lowered), as the verdict's transfer
        return np.where(x >= motor.w_max, np.minimum(dw, 0.0), dw)

    for _ in range(TRANSFER_STEPS):
        ws = np.minimum(rk4(f, ts, ws, h), motor.w_max)
        ts = ts + h
        least = np.minimum(least, ws - r_A * m.output(ts, J)["w_out"])
    i = int(np.argmax(least))
    return float(least[i]), float(t[idx][i])


def theorem2(sh: Shift, sc: Scenario, motor: Motor, veh: Vehicle,
             t_tr: float = DEFAULT_TRANSFER_TIME, horizon: float | None = None
             ) -> ConstantJerk:
    """The least constant level for which Theorem 2's condition (linear transfer) holds."""
    if sh.consts["C5"] != 0:
        return ConstantJerk(None, None, "2", None, None,
                            "Theorem 2 under a constant jerk is carried through for an "
                            "uncoupled model (C5 = 0) only: a coupled one ramps the motor "
                            "(sec:adaptTh2).")
    horizon = float(horizon or HORIZON_S)
    m = _Model(sh, sc, motor, *rates(sh, veh, sc.v0))
    if best_delta_s(m, 0.0, t_tr, horizon)[0] >= 0:
        return ConstantJerk(0.0, 0.0, "2", "necessary and sufficient", None,
                            "the linear transfer needs no jerk.")
    hi = least_true(lambda J: best_delta_s(m, J, t_tr, horizon)[0] >= 0, 0.0, top=J_MAX,
                    rel=1e-8)
    if hi is None:
        return ConstantJerk(None, None, "2", None, None,
                            f"no constant jerk level up to {J_MAX:g} m/s^3 gives "
                            "Delta_S >= 0.")
    t1 = best_delta_s(m, hi, t_tr, horizon)[1]
    return ConstantJerk(hi, -hi, "2", "necessary and sufficient", t1,
                        "on a_r(t) = a_0 + j t, with the transfer linear over t_tr, "
                        f"Delta_S = 0 with the transfer from {t1:.3f} s.")
