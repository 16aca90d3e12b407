"""Forward simulation of one gearshift: the hybrid stick/slip driveline, integrated in time.

An independent check on the no-jerk inverse solutions of :mod:`gearsym.solver`. Where the
solver prescribes the no-jerk trajectory and solves for the torques, this module takes the
torques (motor command, element capacities) as functions of time and integrates the motion.

Model (SI units throughout):

* transmission: the reduced two-degree-of-freedom C-form of the shift (``sh.consts``)::

      I_in  w_in'  = C1 X + C2 Y + C3 T_A + C4 T_B
      I_out w_out' = C5 X + C6 Y + C7 T_A + C8 T_B
      X = T_m - d11 w_in - d12 w_out,   Y = -T_s/F - d21 w_in - d22 w_out

* wheel side: the compliant driveline of the paper's Eq:gen2-3, with the final drive ``F``
  between the output shaft and the wheels::

      T_s    = k (theta_out/F - theta_v) + d (w_out/F - w_v)      (shaft torque at the wheel)
      I_v w_v' = -T_v(v) + T_s,   I_v = m r_w^2,   v = r_w w_v

  ``T_v`` is the generated road load ``gearsym.generated.vehicle.road_load`` (Eq:forces) at
  the current speed, not frozen at the start speed (sampled once into its quadratic in v,
  which is exact and checked).

* states: ``w_in``, ``w_out``, the twist ``theta_out/F - theta_v`` and ``w_v``, plus five
  quadratures (motor work, viscous losses, the two elements' dissipation, road-load work).

* shift elements (``../shared/spec/topology-format.md``): slip ``s = omega_a - omega_b``,
  here ``s_A = k_A (w_in - r_A w_out)`` and ``s_B = k_B (w_in - r_B w_out)``; torque ``T``
  acting ``-T`` on ``a`` and ``+T`` on ``b``. Each element is in one mode:

  - ``"stuck"``: ``s = 0``; the element torque is the reaction that keeps it so, found by
    solving the two C-form equations with ``w_in' = r w_out'`` for (``w_out'``, ``T``);
  - ``"slip+"`` / ``"slip-"`` (friction): ``T = cap(t) * (+1 / -1)``, the sign of the slip;
  - ``"free"`` (one-way, ``s < 0``): ``T = 0``.

  Switching is by ``scipy.integrate.solve_ivp`` events. A slipping element whose slip reaches
  zero tries to stick: a friction element sticks if the reaction needed is within its
  capacity (else it slips on in the other direction), a one-way element if the reaction is
  ``>= 0``. A stuck friction element breaks loose when ``|reaction|`` exceeds its capacity
  (slipping in the direction of the reaction), a one-way element when the reaction would go
  negative (it freewheels). Both elements stuck at once (a tie-up, possible only at
  standstill) is not modelled and raises ``ValueError``.

* motor: the command ``T_m_command(t)`` is clipped to ``[-T_max, T_avail(w_in)]`` with
  ``T_avail(w) = min(T_max, P_max / w)`` (``T_max`` for ``w <= 0``); ``clipped`` records
  the samples where the applied torque differs from the command.

Jerk is computed from the state derivatives, not by differencing:
``jerk = r_w (T_s' - dT_v/dv v') / I_v`` with ``T_s' = k (w_out/F - w_v) + d (w_out'/F -
w_v')``, so it is exact at every sample; with the damper ``d`` it is finite but jumps wherever
``w_out'`` jumps (element switches, input steps).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np
from scipy.integrate import solve_ivp

from ..generated import vehicle as vehicle_load
from .comfort import comfort_metrics
from .types import Scenario, Shift
from .vehicle import Vehicle

Input = Callable[[float], float] | float

#: Modes of a shift element.
STUCK, SLIP_POS, SLIP_NEG, FREE = "stuck", "slip+", "slip-", "free"
_SIGN = {SLIP_POS: 1.0, SLIP_NEG: -1.0}
_N_STATE = 4  # w_in, w_out, twist, w_v; then the quadratures
_QUAD = ("E_motor", "E_damping", "E_clutch_A", "E_clutch_B", "E_road")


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


def no_jerk_initial_state(sh: Shift, veh: Vehicle, sc: Scenario) -> tuple[float, ...]:
    """The no-jerk steady state in gear A at the start of ``sc``: (w_in, w_out, twist, w_v).

    The shaft already carries the wheel load ``T_o``: ``twist = T_o / k``
    (docs/driveline.md, "Eq:tpoutt needs an unstated initial twist"), and ``w_v = w_out/F``.
    """
    w_out = sc.w_out0
    return (sh.consts["r_A"] * w_out, w_out, sc.T_o / veh.k, w_out / sh.consts["F"])


def _as_function(x: Input, name: str) -> Callable[[float], float]:
    if callable(x):
        return x
    value = float(x)
    if math.isnan(value):
        raise ValueError(f"{name}: not a number.")
    return lambda t: value


def _quadratic(fn: Callable) -> tuple[float, float, float]:
    """(c0, c1, c2) of fn(v) = c0 + c1 v + c2 v^2, sampled from the generated road load
    (Eq:forces is quadratic in v; calling it inside the integrator would cost ~0.1 ms per
    call). Checked against two further speeds."""
    f0, fp, fm = (float(fn(v)) for v in (0.0, 1.0, -1.0))
    c = (f0, (fp - fm) / 2, (fp + fm) / 2 - f0)
    for v in (7.5, 45.0):
        exact = float(fn(v))
        if abs(c[0] + c[1] * v + c[2] * v * v - exact) > 1e-9 * (1 + abs(exact)):
            raise RuntimeError("the generated road load is not quadratic in the speed.")
    return c


class _Model:
    """The right-hand side, element torques and event functions of one shift."""

    def __init__(self, sh: Shift, veh: Vehicle, motor_torque, capacity_A, capacity_B):
        c = sh.consts
        self.cv = {name: float(c[name]) for name in (
            "C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "I_in", "I_out", "d11", "d12",
            "d21", "d22")}
        self.kind = {"A": sh.off_kind, "B": sh.on_kind}
        self.one_way = {e: self.kind[e].startswith("one-way") for e in "AB"}
        self.r = {"A": c["r_A"], "B": c["r_B"]}
        self.kgain = {"A": c["k_A"], "B": c["k_B"]}
        self.F = c["F"]
        self.veh = veh
        self.I_v = veh.m * veh.r_w ** 2
        self.motor_torque = _as_function(motor_torque, "motor_torque")
        self.caps = {"A": _as_function(capacity_A, "capacity_A"),
                     "B": _as_function(capacity_B, "capacity_B")}
        self.road = partial(vehicle_load.road_load, veh.m, veh.r_w, veh.A_f, veh.C_d, veh.C_r,
                            veh.rho, veh.g, veh.alpha)
        self.road_poly = _quadratic(lambda v: self.road(v)["T_v"])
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

    # -------------------------------------------------------------- events
    def events(self, modes: dict[str, str]):
        """Terminal events of ``modes``, each tagged with (element, what)."""
        out = []
        for e in "AB":
            if modes[e] == STUCK:
                if self.one_way[e]:
                    out.append(self._event(lambda t, y, e=e: self.reaction(e, t, y, modes),
                                           -1, e, "release-"))
                else:
                    out.append(self._event(
                        lambda t, y, e=e: self._margin(e, t, y, modes, +1), -1, e, "release+"))
                    out.append(self._event(
                        lambda t, y, e=e: self._margin(e, t, y, modes, -1), -1, e, "release-"))
            else:
                direction = -1 if modes[e] == SLIP_POS else +1
                out.append(self._event(lambda t, y, e=e: self.slip(e, y[0], y[1]),
                                       direction, e, "slip zero"))
        return out

    def _margin(self, e, t, y, modes, sign):
        cap = self.cap(e, t)
        if math.isinf(cap):
            return 1.0
        return cap - sign * self.reaction(e, t, y, modes)

    @staticmethod
    def _event(fn, direction, element, what):
        fn.terminal = True
        fn.direction = direction
        fn.tag = (element, what)
        return fn


def _parse_stuck(sh: Shift, stuck: Sequence[str]) -> set[str]:
    names = {"A": "A", "B": "B", sh.off: "A", sh.on: "B"}
    out = set()
    for s in stuck:
        if s not in names:
            raise ValueError(f"stuck: unknown element {s!r} (use 'A', 'B', {sh.off!r} or "
                             f"{sh.on!r}).")
        out.add(names[s])
    if len(out) == 2:
        raise ValueError("both shift elements stuck (a tie-up): not modelled.")
    return out


def simulate(sh: Shift, vehicle: Vehicle, motor_torque: Input, capacity_A: Input,
             capacity_B: Input, t_span: tuple[float, float], initial_state: Sequence[float],
             stuck: Sequence[str] = ("A",), *, breaks: Sequence[float] = (), dt: float = 1e-4,
             rtol: float = 1e-9, max_step: float = 1e-3, max_switches: int = 10000
             ) -> SimResult:
    """Integrate one shift from ``initial_state`` = (w_in, w_out, twist, w_v) over ``t_span``.

    ``motor_torque``, ``capacity_A`` and ``capacity_B`` are functions of time (or constants):
    the motor torque command (N m, clipped to ``[-T_max, T_avail(w_in)]``) and the capacities
    (N m, >= 0; ignored for a one-way element, whose capacity is unlimited in the carrying
    direction). ``stuck`` names the elements stuck at the start ("A"/"B" or the element
    names); their slip must be zero (to 1e-9 relative) and is set exactly to zero. Elements
    not listed slip in the direction of their initial slip (a one-way element must not have a
    positive slip); at zero slip they stick if they can, as after a slip-zero event.
    ``breaks`` are times where an input is discontinuous: the integration restarts there and
    the modes are checked again. ``dt`` is the output sampling step, ``max_step`` the largest
    integration step (keep it below the shortest input feature), ``rtol`` the relative
    tolerance of the DOP853 integrator.

    Use :func:`no_jerk_initial_state` for the no-jerk steady state of a scenario in gear A.
    """
    t0, t_end = float(t_span[0]), float(t_span[1])
    if not t_end > t0:
        raise ValueError(f"t_span {t_span!r}: the end must be after the start.")
    model = _Model(sh, vehicle, motor_torque, capacity_A, capacity_B)
    x0 = np.asarray(initial_state, dtype=float)
    if x0.shape != (_N_STATE,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"initial_state {initial_state!r}: expected four finite numbers "
                         "(w_in, w_out, twist, w_v).")
    y = np.concatenate([x0, np.zeros(len(_QUAD))])
    model.window = (t0, t0)
    modes = _initial_modes(model, t0, y, _parse_stuck(sh, stuck))
    grid = t0 + dt * np.arange(int(math.floor((t_end - t0) / dt + 1e-9)) + 1)
    cuts = sorted({float(b) for b in breaks if t0 < b < t_end} | {t_end})
    atol = np.array([1e-9, 1e-9, 1e-12, 1e-9] + [1e-6] * len(_QUAD))
    segments = []  # (t_start, t_stop, dense, modes, input window)
    switches: list[Switch] = []
    t = t0
    n_switch = 0
    while t < t_end:
        t_stop = next(b for b in cuts if b > t)
        model.window = (np.nextafter(t, t_stop), np.nextafter(t_stop, t))
        modes = _settle(model, t, y, modes, switches)
        events = model.events(modes)
        frozen = dict(modes)
        sol = solve_ivp(lambda tt, yy, fm=frozen: model.rhs(tt, yy, fm), (t, t_stop), y,
                        method="DOP853", rtol=rtol, atol=atol, max_step=max_step,
                        events=events, dense_output=True)
        if sol.status < 0:
            raise RuntimeError(f"integration failed at t = {t:g} s: {sol.message}")
        hits = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        if not hits:
            segments.append((t, t_stop, sol.sol, frozen, model.window))
            t, y = t_stop, sol.y[:, -1].copy()
            continue
        te, i = min(hits)
        y = sol.y_events[i][0].copy()
        segments.append((t, te, sol.sol, frozen, model.window))
        element, what = events[i].tag
        modes = _switch(model, te, y, modes, element, what, switches)
        n_switch += 1
        if n_switch > max_switches:
            raise RuntimeError(f"more than {max_switches} element switches (chattering?) "
                               f"by t = {te:g} s.")
        t = te
    return _sample(model, segments, grid, switches)


def _initial_modes(model: _Model, t0: float, y, stuck: set[str]) -> dict[str, str]:
    """Listed elements stuck (slip set exactly to zero); the others slip in the direction of
    their slip, or, at zero slip, take the mode a slip-zero event would give them."""
    modes: dict[str, str] = {}
    zero = []
    for e in sorted(stuck) + sorted(set("AB") - stuck):
        s = model.slip(e, y[0], y[1])
        scale = 1e-9 * (abs(model.kgain[e]) * (abs(y[0]) + abs(model.r[e] * y[1])) + 1.0)
        if e in stuck:
            if abs(s) > scale:
                raise ValueError(f"element {e} is listed as stuck but slips at {s:g} rad/s.")
            y[0] = model.r[e] * y[1]
            modes[e] = STUCK
        elif model.one_way[e] and s > scale:
            raise ValueError(f"one-way element {e}: initial slip {s:g} rad/s > 0 cannot occur.")
        elif abs(s) <= scale:
            zero.append(e)
            modes[e] = FREE if model.one_way[e] else SLIP_POS  # provisional
        else:
            modes[e] = FREE if model.one_way[e] else (SLIP_POS if s > 0 else SLIP_NEG)
    for e in zero:
        modes = _switch(model, t0, y, modes, e, "slip zero", [])
    return modes


def _settle(model: _Model, t, y, modes, switches) -> dict[str, str]:
    """Release stuck elements whose reaction is out of bounds at the start of a segment."""
    modes = dict(modes)
    for e in "AB":
        if modes[e] != STUCK:
            continue
        T = model.reaction(e, t, y, modes)
        if model.one_way[e]:
            if T < 0:
                switches.append(Switch(float(t), e, STUCK, FREE, "reaction negative"))
                modes[e] = FREE
        else:
            cap = model.cap(e, t)
            if abs(T) > cap * (1 + 1e-12) + 1e-12:
                new = SLIP_POS if T > 0 else SLIP_NEG
                switches.append(Switch(float(t), e, STUCK, new, "capacity exceeded"))
                modes[e] = new
    return modes


def _switch(model: _Model, t, y, modes, e, what, switches) -> dict[str, str]:
    """Apply the transition of element ``e`` after its event ``what`` (y is updated)."""
    modes = dict(modes)
    old = modes[e]
    if old == STUCK:  # a release event
        if model.one_way[e]:
            new, reason = FREE, "reaction negative"
        else:
            new, reason = (SLIP_POS if what == "release+" else SLIP_NEG), "capacity exceeded"
    else:  # the slip reached zero: try to stick
        other = "B" if e == "A" else "A"
        if modes[other] == STUCK:
            raise ValueError(f"t = {t:g} s: element {e} would stick while {other} is stuck "
                             "(a tie-up, only at standstill): not modelled.")
        T = model.reaction(e, t, y, modes)
        if model.one_way[e]:
            new, reason = (STUCK, "slip zero: stick") if T >= 0 else (FREE, "slip zero: free")
        elif abs(T) <= model.cap(e, t) * (1 + 1e-12):
            new, reason = STUCK, "slip zero: stick"
        else:
            new = SLIP_POS if T > 0 else SLIP_NEG
            reason = "slip zero: slip reverses"
        if new == STUCK:
            y[0] = model.r[e] * y[1]
    if new != old:
        switches.append(Switch(float(t), e, old, new, reason))
    modes[e] = new
    return modes


def _sample(model: _Model, segments, grid, switches) -> SimResult:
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
        **{name: Y[:, _N_STATE + i] for i, name in enumerate(_QUAD)},
        switches=tuple(switches), I_v=model.I_v, r_w=model.veh.r_w, F=model.F,
        k=model.veh.k, d=model.veh.d)


# ------------------------------------------------------------------ metrics
def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def metrics(result: SimResult, a_target: float, hole_tol: float = 0.02) -> dict:
    """Drivability and wear figures of a simulated shift.

    * ``peak_jerk``: max |jerk|, m/s^3 (exact samples, see the module docstring).
    * torque hole: the no-jerk wheel torque is ``T_ref(t) = m r_w a_target + T_v(v(t))``
      (Definition 1 at the current road load). The shortfall is ``(T_ref - T_s) sign(T_ref)``
      (for braking, a shaft torque smaller in magnitude than the demand). The hole is where
      the shortfall exceeds ``hole_tol |T_ref|`` (default 2 %): ``hole_duration`` (s, total
      time), ``hole_start``/``hole_end`` (s, first and last such sample, None if none),
      ``hole_depth`` (largest shortfall, N m) and ``hole_depth_rel`` (largest shortfall /
      |T_ref|).
    * ``E_clutch_A``, ``E_clutch_B``: dissipated energy per element, integral of
      |T slip| dt, J.
    * ``vdv``: vibration dose value (integral of (a - a_target)^4 dt)^(1/4), m/s^1.75, of the
      vehicle acceleration deviation. Unweighted; ``vdv_wd`` and ``rms_wd`` are the ISO
      2631-1 W_d-weighted VDV (m/s^1.75) and RMS (m/s^2), ``peak_jerk_filtered`` the peak
      jerk after a 10 Hz two-pole low-pass (``jerk_cutoff_hz``), see :mod:`.comfort`.
    * ``clipped_time``: how long the motor command was clipped, s; ``clip_start``: first
      clipped sample (None if never).
    * ``accel_min``, ``accel_max``, m/s^2.
    """
    r = result
    t = r.t
    T_ref = r.m * r.r_w * a_target + r.T_v
    shortfall = (T_ref - r.T_s) * np.sign(T_ref)
    in_hole = shortfall > hole_tol * np.abs(T_ref)
    holes = np.flatnonzero(in_hole)
    a_dev = r.accel - a_target
    clips = np.flatnonzero(r.clipped)
    return {
        "peak_jerk": float(np.max(np.abs(r.jerk))),
        "hole_tol": hole_tol,
        "hole_duration": _trapz(in_hole.astype(float), t),
        "hole_start": float(t[holes[0]]) if len(holes) else None,
        "hole_end": float(t[holes[-1]]) if len(holes) else None,
        "hole_depth": float(max(np.max(shortfall), 0.0)),
        "hole_depth_rel": float(max(np.max(np.divide(
            shortfall, np.abs(T_ref), out=np.zeros_like(shortfall), where=T_ref != 0)), 0.0)),
        "E_clutch_A": float(r.E_clutch_A[-1] - r.E_clutch_A[0]),
        "E_clutch_B": float(r.E_clutch_B[-1] - r.E_clutch_B[0]),
        "vdv": _trapz(a_dev ** 4, t) ** 0.25,
        "clipped_time": _trapz(r.clipped.astype(float), t),
        "clip_start": float(t[clips[0]]) if len(clips) else None,
        "accel_min": float(np.min(r.accel)),
        "accel_max": float(np.max(r.accel)),
        **comfort_metrics(t, a_dev, r.jerk),
    }
