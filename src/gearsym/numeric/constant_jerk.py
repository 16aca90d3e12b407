"""The least constant jerk level (issue 16, item 3): the smallest |j| for which the deciding
theorem's condition holds when the vehicle follows ``a_r(t) = a_0 + j t`` over the shift
instead of a constant acceleration (the paper's section sec:thmadaptkin), from the SymPy
derivation of :mod:`gearsym.symbolic.jerk` rendered into ``generated/cform.py``
(``jerk_theorem1``, ``jerk_sync``, ``jerk_output``); no SymPy here. Theorem 2 (uncoupled
friction upshift, linear transfer) is :mod:`gearsym.numeric.constant_jerk_t2`. Every level
also lets gear B carry the lowered demand at the shift's end (the verdict's gear-B check).

- Theorem 1 (one-way upshift): the motor at gear-A speed at the end of the torque phase
  needs ``T_m(t_tr; j)`` (affine in j) and ``P_m(t_tr; j)`` (quadratic, Eq:Pttr); the level is
  the least ``J >= 0`` with ``T_m <= T_max`` and ``P_m <= P_max`` at ``j = -J``. Necessary
  (the one-way clutch's argument does not use the trajectory's shape); not shown sufficient.
- Theorem 3 (power-on downshift, torque-limited): the inertia phase at ``T_m = T_max`` with
  the on-coming element open synchronises at some ``t_s`` within the horizon iff
  ``f(t_s; j) = A(t_s) + j B(t_s) >= 0`` for some ``t_s`` (``f = w_in - r_B w_out``, zero at
  gear-B speed, negative at the start), so the least level is ``min_t`` of the level that
  makes ``f(t)`` reach 0 at t, found on a grid and refined. Necessary and sufficient under
  Theorem 3's premises, checked at the answer: the motor stays torque-limited
  (``T_max w_in <= P_max``) and within ``w_max``, and the off-going element only brakes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar

from ..generated import cform
from ..generated import vehicle as vehicle_load
from .adapters import call
from .gear_b import motor_in_gear
from .types import DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift, Verdict
from .vehicle import Vehicle

#: The horizon of Theorem 3's search without ``max_sync_time``, s (the oracle's bound on an
#: inertia phase, :data:`gearsym.numeric.ocp.INERTIA_PHASE_MAX`).
HORIZON_S = 5.0
GRID = 4000
KEYS = ("least_constant_jerk_mps3", "constant_jerk")


@dataclass(frozen=True)
class ConstantJerk:
    """The answer: ``level_mps3`` = |j| (0 where no jerk is needed, None where no theorem's
    adaptation applies or none was found), the signed ``jerk_mps3``, the ``theorem`` used,
    whether its condition is ``necessary`` only or ``necessary and sufficient``, Theorem 3's
    synchronisation time ``t_s`` at that level, and a one-line ``reason``."""

    level_mps3: float | None
    jerk_mps3: float | None
    theorem: str | None
    condition: str | None
    t_s: float | None
    reason: str

    def to_dict(self) -> dict:
        return asdict(self)


def rates(sh: Shift, veh: Vehicle, speed: float) -> tuple[float, float]:
    """``(d j_out/d j, d dT_o/d j)``: the output-shaft jerk and the wheel load's rate per unit
    vehicle jerk (``j_out = F j / r_w``; ``dT_o = (dT_o/da_r) j``, Definition 1's exact gain)."""
    road = dict(m=veh.m, r_w=veh.r_w, A_f=veh.A_f, C_d=veh.C_d, C_r=veh.C_r, rho=veh.rho,
                g=veh.g, alpha=veh.alpha, v=speed)
    return sh.consts["F"] / veh.r_w, float(vehicle_load.output_torque_affine(**road)["T_o/a_r"])


def gear_b_carries(sh: Shift, sc: Scenario, motor: Motor, j_rates: tuple[float, float],
                   j: float, t_end) -> np.ndarray:
    """Gear B carries the constant-jerk trajectory's demand at the shift's end ``t_end``
    (the verdict's gear-B check, :mod:`gearsym.numeric.gear_b`, at the lowered
    acceleration): the motor's need within ``T_avail`` and ``w_max`` there."""
    o = call(cform.jerk_output, {"w_out0": sc.w_out0, "a_out": sc.a_out,
                                 "j_out": j * j_rates[0], "T_o": sc.T_o,
                                 "dT_o": j * j_rates[1], "t": t_end})
    need = call(cform.stuck_B, sh.consts, o)
    g = motor_in_gear(motor, sh.consts["r_B"] * o["w_out"], need["T_m"])
    return ~g["over_speed"] & ~g["over_torque"]


def _least_root(values: list[tuple[float, float]], limit: float, degree: int) -> list[float]:
    """Real roots ``J >= 0`` of ``p(J) = limit`` for the polynomial through ``values``."""
    J, y = zip(*values)
    c = np.polyfit(J, y, degree)
    c[-1] -= limit
    return [float(r.real) for r in np.roots(c) if abs(r.imag) < 1e-9 * (1 + abs(r)) and
            r.real >= 0]


def theorem1(sh: Shift, sc: Scenario, motor: Motor, veh: Vehicle,
             t_tr: float = DEFAULT_TRANSFER_TIME) -> ConstantJerk:
    """Theorem 1 with a constant jerk: the least J >= 0 with ``T_m(t_tr; -J) <= T_max`` and
    ``P_m(t_tr; -J) <= P_max`` (Eq:Pttr on the constant-jerk trajectory)."""
    ju, Tu = rates(sh, veh, sc.v0)

    def at(J: float) -> dict:
        return call(cform.jerk_theorem1, sh.consts, {
            "w_out0": sc.w_out0, "a_out": sc.a_out, "j_out": -J * ju, "T_o": sc.T_o,
            "dT_o": -J * Tu, "t": t_tr})

    pts = {J: at(J) for J in (0.0, 1.0, 2.0)}

    def ok(J: float) -> bool:
        r = at(J)
        return (r["T_m"] <= motor.T_max * (1 + 1e-9)
                and r["P_m"] <= motor.P_max * (1 + 1e-9))

    cands = sorted({0.0, *_least_root([(J, r["P_m"]) for J, r in pts.items()], motor.P_max, 2),
                    *_least_root([(J, r["T_m"]) for J, r in pts.items()], motor.T_max, 1)})
    J = next((c for c in cands if ok(c)), None)
    if J is not None and not gear_b_carries(sh, sc, motor, (ju, Tu), -J, t_tr):
        J = least_true(lambda x: bool(gear_b_carries(sh, sc, motor, (ju, Tu), -x, t_tr)
                                       and ok(x)), J)
    if J is None:
        return ConstantJerk(None, None, "1", "necessary", None,
                            "no constant jerk level brings Eq:Pttr within the motor's limits.")
    return ConstantJerk(J, -J, "1", "necessary", None,
                        "on a_r(t) = a_0 + j t the motor's torque and power at the end of "
                        "the torque phase are within its limits (sufficiency with j != 0 "
                        "not shown).")


def least_true(good, lo: float, hi: float = 1.0, top: float = 100.0,
               rel: float = 1e-10) -> float | None:
    """The least x in (lo, top] with ``good(x)`` (``good`` monotone: false, then true), to
    ``rel`` of x, by doubling then bisection; None where ``good`` fails up to ``top``."""
    hi = max(hi, 2 * lo)
    while not good(hi):
        lo, hi = hi, 2 * hi
        if hi > top:
            return None
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if good(mid) else (mid, hi)
    return hi


def _sync_state(sh: Shift, sc: Scenario, motor: Motor, t, j_out: float, dT_o: float) -> dict:
    return call(cform.jerk_sync, sh.consts, {
        "w_in0": sh.consts["r_A"] * sc.w_out0, "w_out0": sc.w_out0, "a_out": sc.a_out,
        "j_out": j_out, "T_m": motor.T_max, "T_o": sc.T_o, "dT_o": dT_o, "t": t})


@dataclass(frozen=True)
class _Rates:
    ju: float  # d j_out / d j
    Tu: float  # d dT_o / d j
    t_tr: float


def theorem3(sh: Shift, sc: Scenario, motor: Motor, veh: Vehicle,
             horizon: float | None = None, t_tr: float = DEFAULT_TRANSFER_TIME
             ) -> ConstantJerk:
    """Theorem 3 with a constant jerk: the least |j| for which the inertia phase at T_max
    (Eq:thm3adapt on the constant-jerk trajectory) reaches gear-B speed within ``horizon``
    (s; ``max_sync_time``, else :data:`HORIZON_S`) with Theorem 3's premises holding."""
    horizon = float(horizon or HORIZON_S)
    k = call(cform.sync_coefficients, sh.consts, {
        "w_in0": 0.0, "w_out0": sc.w_out0, "a_out": sc.a_out, "T_m": motor.T_max,
        "T_o": sc.T_o})["k"]
    if not k > 0:
        return ConstantJerk(None, None, "3", None, None,
                            "Theorem 3's constant-jerk form needs a damped motor (k > 0).")
    jr = _Rates(*rates(sh, veh, sc.v0), t_tr)
    grid = np.linspace(0.0, horizon, GRID + 1)[1:]
    best = None
    for sign in (-1.0, 1.0):
        r = _least_for_sign(sh, sc, motor, jr, sign, grid)
        if r is not None and (best is None or r.level_mps3 < best.level_mps3):
            best = r
    if best is not None:
        return best
    return ConstantJerk(None, None, "3", None, None,
                        f"no constant jerk level synchronises within {horizon:g} s with "
                        "Theorem 3's premises holding.")


def _level(sh, sc, motor, jr, sign: float, t) -> np.ndarray:
    """The level J >= 0 at which ``j = sign J`` makes f reach 0 at t: f = A + j B is affine
    in j (inf where that sign only delays the synchronisation)."""
    t = np.asarray(t, dtype=float)
    A = _sync_state(sh, sc, motor, t, 0.0, 0.0)["f"]
    B = _sync_state(sh, sc, motor, t, jr.ju, jr.Tu)["f"] - A
    with np.errstate(divide="ignore", invalid="ignore"):
        lv = np.where(sign * B > 0, np.maximum(-A / (sign * B), 0.0), np.inf)
    return np.where(A >= 0, 0.0, lv)


def _least_for_sign(sh, sc, motor, jr, sign, grid) -> ConstantJerk | None:
    """The least level of one sign: the global least of the level over the grid (refined),
    if the premises hold up to its first synchronisation; else the least candidate where they
    do, refined by bisection to where a premise starts to fail (then only sufficient)."""
    lv = _level(sh, sc, motor, jr, sign, grid)
    if not np.isfinite(lv).any():
        return None
    i = int(np.argmin(lv))
    J, t_s = float(lv[i]), float(grid[i])
    if J > 0:
        lo, hi = (grid[i - 1] if i else 0.0), grid[min(i + 1, len(grid) - 1)]
        r = minimize_scalar(lambda x: float(_level(sh, sc, motor, jr, sign, x)),
                            bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        if r.fun < J:
            J, t_s = float(r.fun), float(r.x)
    broken = _broken(sh, sc, motor, jr, sign * J, t_s)
    if not broken:
        return ConstantJerk(J, sign * J, "3", "necessary and sufficient", t_s,
                            "on a_r(t) = a_0 + j t the inertia phase at T_max reaches "
                            f"gear-B speed at {t_s:.4f} s.")
    # candidates: each grid level with its first synchronisation, by increasing level
    order = [c for c in np.argsort(lv) if np.isfinite(lv[c])]
    for c in order[:: max(1, len(order) // 200)]:
        first = int(np.argmax(lv <= lv[c]))
        if not _broken(sh, sc, motor, jr, sign * lv[c], grid[first]):
            return _refine(sh, sc, motor, jr, sign, grid, lv, first, broken)
    return None


def _refine(sh, sc, motor, jr, sign, grid, lv, good: int, broken: str) -> ConstantJerk:
    """Bisect the synchronisation time between the good candidate and the neighbour towards
    the least level, where the premise ``broken`` starts to fail."""
    bad = good + 1 if good + 1 < len(grid) and lv[good + 1] < lv[good] else good - 1
    a, b = float(grid[good]), float(grid[max(bad, 0)])
    for _ in range(50):
        m = 0.5 * (a + b)
        ok = not _broken(sh, sc, motor, jr, sign * float(_level(sh, sc, motor, jr,
                                                                     sign, m)), m)
        a, b = (m, b) if ok else (a, m)
    J = float(_level(sh, sc, motor, jr, sign, a))
    return ConstantJerk(J, sign * J, "3", "sufficient", a,
                        f"on a_r(t) = a_0 + j t the inertia phase at T_max reaches gear-B "
                        f"speed at {a:.4f} s; a lower level would need a longer phase where "
                        f"{broken}.")


def _broken(sh, sc, motor, jr, j: float, t_s: float) -> str:
    """The first of Theorem 3's premises that fails along the inertia phase at level ``j``
    up to ``t_s`` (sampled), or gear B's check after the torque phase, or ''."""
    st = _sync_state(sh, sc, motor, np.linspace(0.0, t_s, 400), j * jr.ju, j * jr.Tu)
    w_peak = float(np.max(st["w_in"]))
    brakes = bool(np.all(np.sign(sh.consts["k_A"]) * st["T_A"] >= -1e-9 * motor.T_max))
    for what, bad in (
            ("the motor leaves its torque-limited region (T_max w_in > P_max)",
             motor.T_max * w_peak > motor.P_max * (1 + 1e-9)),
            ("the motor passes w_max", w_peak > motor.w_max * (1 + 1e-9)),
            ("the off-going element would have to drive", not brakes),
            ("gear B cannot carry the demand at the end of the shift",
             not gear_b_carries(sh, sc, motor, (jr.ju, jr.Tu), j, t_s + jr.t_tr))):
        if bad:
            return what
    return ""


def for_verdict(v: Verdict, s, t_tr: float = DEFAULT_TRANSFER_TIME,
                max_sync_time: float | None = None) -> ConstantJerk:
    """The constant-level answer for a verdict of the theorem that decided it: 0 where the
    verdict is feasible, Theorem 1's, 2's or 3's adaptation where it is not, None elsewhere
    (blocked before the shift, the braking shift)."""
    if "blocked_by" in v.values:
        return ConstantJerk(None, None, None, None, None,
                            f"blocked before the shift ({v.values['blocked_by']}).")
    if v.theorem not in ("1", "2", "3"):
        return ConstantJerk(None, None, None, None, None,
                            f"no constant-jerk adaptation for Theorem {v.theorem}'s verdict "
                            "(Theorems 1 to 3 only).")
    if v.feasible:
        return ConstantJerk(0.0, 0.0, v.theorem, None, None,
                            "a no-jerk shift exists: the level is 0.")
    if v.theorem == "1":
        return theorem1(s.shift, s.scenario, s.motor, s.vehicle, t_tr)
    if v.theorem == "2":
        from .constant_jerk_t2 import theorem2

        r = theorem2(s.shift, s.scenario, s.motor, s.vehicle, t_tr, max_sync_time)
        if r.level_mps3 and v.values.get("transfer_profile") != "linear":
            # the verdict chose among every admissible transfer; the level is the linear one's
            r = replace(r, condition="sufficient")
        return r
    return theorem3(s.shift, s.scenario, s.motor, s.vehicle, max_sync_time, t_tr)


def attach(v: Verdict, s, t_tr: float = DEFAULT_TRANSFER_TIME,
           max_sync_time: float | None = None) -> None:
    """JSON ``least_constant_jerk_mps3`` (null where no adaptation applies) and
    ``constant_jerk`` (the whole :class:`ConstantJerk`)."""
    r = for_verdict(v, s, t_tr, max_sync_time)
    v.values["least_constant_jerk_mps3"] = r.level_mps3
    v.values["constant_jerk"] = r.to_dict()


def text(v: Verdict) -> list[str]:
    """The text line of ``check --least-jerk`` for the constant level."""
    d = v.values.get("constant_jerk")
    if d is None:
        return []
    if d["level_mps3"] is None:
        return [f"least constant jerk level: none ({d['reason']})"]
    how = f"Theorem {d['theorem']}" + (f", {d['condition']}" if d["condition"] else "")
    return [f"least constant jerk level: {d['level_mps3']:.4f} m/s^3 ({how}): {d['reason']}"]
