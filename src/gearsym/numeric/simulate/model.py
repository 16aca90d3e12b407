"""The hybrid stick/slip model of one shift: the C-form right-hand side, element torques and
stuck reactions, the motor limit, the road load and the jerk (the model is described in
:mod:`gearsym.numeric.simulate`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

from ...generated import vehicle as vehicle_load
from ..types import Scenario, Shift
from ..vehicle import Vehicle

Input = Callable[[float], float] | float

#: Modes of a shift element.
STUCK, SLIP_POS, SLIP_NEG, FREE = "stuck", "slip+", "slip-", "free"
_SIGN = {SLIP_POS: 1.0, SLIP_NEG: -1.0}
N_STATE = 4  # w_in, w_out, twist, w_v; then the quadratures
QUADRATURES = ("E_motor", "E_damping", "E_clutch_A", "E_clutch_B", "E_road")


def no_jerk_initial_state(sh: Shift, veh: Vehicle, sc: Scenario) -> tuple[float, ...]:
    """The no-jerk steady state in gear A at the start of ``sc``: (w_in, w_out, twist, w_v).

    The shaft already carries the wheel load ``T_o``: ``twist = T_o / k``
    (docs/driveline.md, "Eq:tpoutt needs an unstated initial twist"), and ``w_v = w_out/F``.
    """
    w_out = sc.w_out0
    return (sh.consts["r_A"] * w_out, w_out, sc.T_o / veh.k, w_out / sh.consts["F"])


def as_function(x: Input, name: str) -> Callable[[float], float]:
    if callable(x):
        return x
    value = float(x)
    if math.isnan(value):
        raise ValueError(f"{name}: not a number.")
    return lambda t: value


def road_quadratic(veh: Vehicle) -> tuple[float, float, float]:
    """(c0, c1, c2) of the road load T_v = c0 + c1 v + c2 v^2 (Eq:forces), exact from SymPy
    (``road_load_polynomial``); calling the road load inside the integrator would cost ~0.1 ms
    per call."""
    c = vehicle_load.road_load_polynomial(m=veh.m, r_w=veh.r_w, A_f=veh.A_f, C_d=veh.C_d,
                                          C_r=veh.C_r, rho=veh.rho, g=veh.g, alpha=veh.alpha)
    return c["T_v0"], c["T_v1"], c["T_v2"]


class Model:
    """The right-hand side, element torques, reactions and jerk of one shift."""

    def __init__(self, sh: Shift, veh: Vehicle, motor_torque, capacity_A, capacity_B,
                 road_speed: float | None = None):
        c = sh.consts
        self.cv = {name: float(c[name]) for name in (
            "C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "I_in", "I_out", "d11", "d12",
            "d21", "d22")}
        self.one_way = {"A": sh.off_one_way, "B": sh.on_one_way}
        self.r = {"A": c["r_A"], "B": c["r_B"]}
        self.kgain = {"A": c["k_A"], "B": c["k_B"]}
        self.F = c["F"]
        self.veh = veh
        self.I_v = veh.m * veh.r_w ** 2
        self.motor_torque = as_function(motor_torque, "motor_torque")
        self.caps = {"A": as_function(capacity_A, "capacity_A"),
                     "B": as_function(capacity_B, "capacity_B")}
        self.road = partial(vehicle_load.road_load, veh.m, veh.r_w, veh.A_f, veh.C_d, veh.C_r,
                            veh.rho, veh.g, veh.alpha)
        self.road_poly = road_quadratic(veh)
        if road_speed is not None:  # Definition 1's premise: T_v held at its start value
            c0, c1, c2 = self.road_poly
            self.road_poly = (c0 + (c1 + c2 * road_speed) * road_speed, 0.0, 0.0)
        # Inputs are evaluated at times clamped into the current integration segment, one ulp
        # inside its ends: at a breakpoint or a switch the segment ending there sees the
        # input's limit from the left, the next one the limit from the right.
        self.window = (-math.inf, math.inf)

    # -------------------------------------------------------------- inputs
    def cap(self, e: str, t: float) -> float:
        value = float(self.caps[e](t))
        if not value >= 0:  # also catches nan
            raise ValueError(f"capacity_{e}({t:g}) = {value!r}: capacities must be >= 0.")
        return value

    def T_avail(self, w_in: float) -> float:
        veh = self.veh
        return veh.T_max if w_in <= 0 else min(veh.T_max, veh.P_max / w_in)

    def T_v(self, v: float) -> float:
        c0, c1, c2 = self.road_poly
        return c0 + (c1 + c2 * v) * v

    def dT_v_dv(self, v: float) -> float:
        return self.road_poly[1] + 2 * self.road_poly[2] * v

    def slip(self, e: str, w_in: float, w_out: float) -> float:
        return self.kgain[e] * (w_in - self.r[e] * w_out)

    # -------------------------------------------------------------- dynamics
    def evaluate(self, t: float, y, modes: dict[str, str]) -> dict:
        """Everything at (t, y) in ``modes``: torques, derivatives, powers."""
        c = self.cv
        t = min(max(t, self.window[0]), self.window[1])  # inputs: limits from inside
        w_in, w_out, tw, w_v = (float(y[0]), float(y[1]), float(y[2]), float(y[3]))
        T_cmd = float(self.motor_torque(t))
        if not math.isfinite(T_cmd):
            raise ValueError(f"motor_torque({t:g}) = {T_cmd!r}: not finite.")
        T_av = self.T_avail(w_in)
        T_m = min(max(T_cmd, -self.veh.T_max), T_av)
        dtw = w_out / self.F - w_v
        T_s = self.veh.k * tw + self.veh.d * dtw
        X = T_m - c["d11"] * w_in - c["d12"] * w_out
        Y = -T_s / self.F - c["d21"] * w_in - c["d22"] * w_out
        T = {}
        stuck = [e for e in "AB" if modes[e] == STUCK]
        for e in "AB":
            if modes[e] in _SIGN:
                T[e] = _SIGN[modes[e]] * self.cap(e, t)
            elif modes[e] == FREE:
                T[e] = 0.0
        # column of each element torque in the two C-form rows
        col = {"A": (c["C3"], c["C7"]), "B": (c["C4"], c["C8"])}
        f_in = c["C1"] * X + c["C2"] * Y
        f_out = c["C5"] * X + c["C6"] * Y
        for e, Te in T.items():
            f_in += col[e][0] * Te
            f_out += col[e][1] * Te
        if not stuck:
            dw_in, dw_out = f_in / c["I_in"], f_out / c["I_out"]
        elif len(stuck) == 1:
            e = stuck[0]
            r = self.r[e]
            # [I_in r, -cE_in; I_out, -cE_out] [a, T_e] = [f_in, f_out]
            a11, a12, a21, a22 = c["I_in"] * r, -col[e][0], c["I_out"], -col[e][1]
            det = a11 * a22 - a12 * a21
            dw_out = (f_in * a22 - a12 * f_out) / det
            T[e] = (a11 * f_out - a21 * f_in) / det
            dw_in = r * dw_out
        else:
            raise ValueError("both shift elements stuck (a tie-up): not modelled.")
        v = self.veh.r_w * w_v
        T_v = self.T_v(v)
        dw_v = (T_s - T_v) / self.I_v
        s_A, s_B = self.slip("A", w_in, w_out), self.slip("B", w_in, w_out)
        P_damp = (c["d11"] * w_in * w_in + (c["d12"] + c["d21"]) * w_in * w_out
                  + c["d22"] * w_out * w_out + self.veh.d * dtw * dtw)
        return {"T_cmd": T_cmd, "T_avail": T_av, "T_m": T_m, "T_s": T_s, "T_v": T_v,
                "T_A": T["A"], "T_B": T["B"], "slip_A": s_A, "slip_B": s_B,
                "dw_in": dw_in, "dw_out": dw_out, "dtw": dtw, "dw_v": dw_v, "v": v,
                "P_motor": T_m * w_in, "P_damp": P_damp, "P_A": abs(T["A"] * s_A),
                "P_B": abs(T["B"] * s_B), "P_road": T_v * w_v}

    def rhs(self, t, y, modes):
        q = self.evaluate(t, y, modes)
        return [q["dw_in"], q["dw_out"], q["dtw"], q["dw_v"], q["P_motor"], q["P_damp"],
                q["P_A"], q["P_B"], q["P_road"]]

    def reaction(self, e: str, t: float, y, modes: dict[str, str]) -> float:
        """The torque element ``e`` would carry if stuck now (others in ``modes``)."""
        return self.evaluate(t, y, {**modes, e: STUCK})[f"T_{e}"]

    def jerk(self, q: dict) -> float:
        veh = self.veh
        dT_s = veh.k * q["dtw"] + veh.d * (q["dw_out"] / self.F - q["dw_v"])
        dv = veh.r_w * q["dw_v"]
        return veh.r_w * (dT_s - self.dT_v_dv(q["v"]) * dv) / self.I_v
