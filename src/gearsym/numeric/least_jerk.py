"""The least jerk (issue 16, item 3): where no no-jerk shift exists, the smallest peak vehicle
jerk (m/s^3) of a shift under the same limits, by the optimal-control oracle of
:mod:`gearsym.numeric.ocp` with Definition 1's no-jerk equality relaxed to ``|jerk| <= J``
and J minimised.

The formulation is :mod:`gearsym.numeric.ocp`'s (the same phases and phase order, element
laws, motor torque, power and speed limits, ``dTdt_max``, start in the scenario's state in
gear A, end locked in gear B after a hold), with the output trajectory set free:

- the output speed ``w_out`` becomes a state and the vehicle acceleration ``a(t)`` (m/s^2)
  an unknown at every node; the wheel load follows it through the vehicle equation
  (Eq:gen3 with a stiff driveline, Eq:forces): ``T_o = T_o0 + (dT_o/da) a`` with the exact
  gains of ``generated/vehicle.py: output_torque_affine`` (``T_o/a_r = m r_w``), the road
  load ``T_v`` held at its value at the start as the paper holds it over a shift;
  ``dw_out = F a / r_w`` (the scenario's own kinematics);
- both reduced equations (the C-form's, ``generated/cform.py: residuals_affine``) hold at
  every node, the input and output speeds by trapezoidal collocation;
- the vehicle jerk ``da/dt`` is bounded by ``J`` between every two nodes (``a`` is piecewise
  linear and continuous from phase to phase, so its peak jerk is the largest slope);
- ``a = a_r`` (the scenario's acceleration, the driver's demand) at the start and again at
  the end of the hold in gear B: the shift must give the demand back;
- the objective is ``J`` (plus a small regularisation of the torques and the shift's
  length, 1e-5 of it).

Where the no-jerk verdict is feasible the least jerk is 0 by construction (the no-jerk shift
is a shift with ``J = 0``) and the optimiser is not run. Where it is not, IPOPT's answer is a
local optimum: a shift with that peak jerk exists (the witness, checked after the solve at
every node to :data:`gearsym.numeric.ocp.TOL`), but a smaller one may exist elsewhere:
evidence, not proof, of the least. The numeric path does not import SymPy.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ..generated import vehicle as vehicle_load
from . import constant_jerk
from .ocp import (
    INERTIA_PHASE_MAX,
    POWER_MID,
    TOL,
    Phase,
    casadi,
    duration_bounds,
    element_laws,
    element_mode,
    parameters,
    phases_of,
    power_between_nodes,
)
from .types import DEFAULT_DTDT_MAX, DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift, Verdict
from .vehicle import Vehicle

if TYPE_CHECKING:
    from ..api import ShiftMap
    from .setup import Setup

NV = 6  # unknowns a node: w_in, w_out, T_m, T_A, T_B, a (scaled)
J_SCALE = 10.0  # m/s^3, the scale of the jerk bound
MIN_STEP = 1e-4  # s: shorter node steps are left out of the witness's peak jerk
REG = 1e-5  # weight of the regularisation relative to J / J_SCALE
#: The JSON keys the least jerk adds to a verdict (``check --least-jerk``).
JERK_KEYS = ("least_jerk_mps3", "least_jerk", "jerk_budget_mps3", "jerk_budget_met",
             *constant_jerk.KEYS)
#: Default contour levels of ``gearsym map --least-jerk``, m/s^3.
DEFAULT_LEVELS = (2.0, 5.0, 10.0)

_EXTRA = ("T_o0", "T_o1", "a_r", "dw_per_a", "wo_scale", "a_scale")


@dataclass
class Problem:
    solver: object
    g_fun: object
    lbg: np.ndarray
    ubg: np.ndarray
    labels: list
    phases: tuple[Phase, ...]
    offsets: list
    n_x: int


def _param_names() -> tuple[str, ...]:
    from .ocp import PARAMS

    return (*PARAMS, *_EXTRA)


@cache
def build_problem(phases: tuple[Phase, ...], one_way_A: bool, one_way_B: bool) -> Problem:
    """The least-jerk NLP of one phase structure (see the module's docstring); the last
    unknown is ``J / J_SCALE``."""
    ca = casadi()
    names = _param_names()
    P = ca.SX.sym("p", len(names))
    p = dict(zip(names, ca.vertsplit(P)))
    ws, Ts, wos, As = p["w_scale"], p["T_scale"], p["wo_scale"], p["a_scale"]
    Jv = ca.SX.sym("J")
    J = J_SCALE * Jv
    xs, g, lbg, ubg, labels = [], [], [], [], []
    reg = 0

    def add(expr, lo, hi, label):
        g.append(expr)
        lbg.append(lo)
        ubg.append(hi)
        labels.append(label)

    offsets = []
    prev = None
    for ip, ph in enumerate(phases):
        tau = ca.SX.sym(f"tau{ip}")
        offsets.append(sum(x.numel() for x in xs))
        xs.append(tau)
        nodes = [ca.SX.sym(f"x{ip}_{k}", NV) for k in range(ph.nodes)]
        xs.extend(nodes)
        mA = element_mode(ph.A, "A", one_way_A)
        mB = element_mode(ph.B, "B", one_way_B)
        h = tau / (ph.nodes - 1)
        dws, dwos = [], []
        for k, v in enumerate(nodes):
            where = (ph.name, k)
            w, w_out, Tm, TA, TB = ws * v[0], wos * v[1], Ts * v[2], Ts * v[3], Ts * v[4]
            a = As * v[5]
            T_o = p["T_o0"] + p["T_o1"] * a  # Eq:gen3 (stiff), Eq:forces at the start speed
            dw_out = p["dw_per_a"] * a
            rest = (p["input/w_in"] * w + p["input/w_out"] * w_out + p["input/T_m"] * Tm
                    + p["input/T_o"] * T_o + p["input/T_A"] * TA + p["input/T_B"] * TB)
            dw = -rest / p["input/dw_in"]
            dws.append(dw)
            dwos.append(dw_out)
            out = (p["output/w_in"] * w + p["output/w_out"] * w_out
                   + p["output/dw_out"] * dw_out + p["output/T_m"] * Tm
                   + p["output/T_o"] * T_o + p["output/T_A"] * TA + p["output/T_B"] * TB)
            add(out / Ts, 0, 0, ("output equation", "N m", "T", *where))
            add(Tm * w / p["P_max"], -1, 1, ("motor power limit", "W", "P", *where))
            for e, m, one_way, Te in (("A", mA, one_way_A, TA), ("B", mB, one_way_B, TB)):
                element_laws(add, p, e, m, one_way, Te, w, w_out, dw, dw_out, ws, Ts, where)
        for k in range(ph.nodes - 1):
            a_, b_ = nodes[k], nodes[k + 1]
            add((ws * (b_[0] - a_[0]) - h / 2 * (dws[k] + dws[k + 1])) / ws, 0, 0,
                ("input equation (collocation)", "rad/s", "w", ph.name, k))
            add((wos * (b_[1] - a_[1]) - h / 2 * (dwos[k] + dwos[k + 1])) / wos, 0, 0,
                ("output speed (collocation)", "rad/s", "w", ph.name, k))
            add(power_between_nodes(ws * a_[0], ws * b_[0], Ts * a_[2], Ts * b_[2], dws[k],
                                    dws[k + 1], h) / p["P_max"], -POWER_MID, POWER_MID,
                ("motor power limit (between nodes)", "W", "P", ph.name, k))
            da = As * (b_[5] - a_[5])
            add((da - J * h) / J_SCALE, -ca.inf, 0, ("vehicle jerk bound", "m/s^3", "J",
                                                     ph.name, k))
            add((da + J * h) / J_SCALE, 0, ca.inf, ("vehicle jerk bound", "m/s^3", "J",
                                                    ph.name, k))
            for j, e, one_way in ((3, "A", one_way_A), (4, "B", one_way_B)):
                if not one_way:
                    step = (b_[j] - a_[j]) * Ts
                    label = (f"element {e} torque-rate limit (excess over one step)", "N m",
                             "T", ph.name, k)
                    add((step - p["dTdt_max"] * h) / Ts, -ca.inf, 0, label)
                    add((step + p["dTdt_max"] * h) / Ts, 0, ca.inf, label)
            reg += sum((b_[j] - a_[j]) ** 2 for j in (2, 3, 4))
        first, last = nodes[0], nodes[-1]
        if prev is None:
            add(first[0] - p["r_A"] * p["w_out0"] / ws, 0, 0,
                ("start in gear A", "rad/s", "w", ph.name, 0))
            add(first[1] - p["w_out0"] / wos, 0, 0, ("start speed", "rad/s", "w", ph.name, 0))
            add(first[5] - p["a_r"] / As, 0, 0, ("start at the demanded acceleration",
                                                 "m/s^2", "a", ph.name, 0))
            if not one_way_A:
                add(first[3] - p["T_A0"] / Ts, 0, 0,
                    ("element A starts at its gear-A torque", "N m", "T", ph.name, 0))
            if not one_way_B:
                add(first[4], 0, 0, ("element B starts open", "N m", "T", ph.name, 0))
        else:
            for j, what in ((0, "speed continuity"), (1, "output speed continuity"),
                            (5, "acceleration continuity")):
                add(first[j] - prev[j], 0, 0, (what, "", "w", ph.name, 0))
            for j, one_way in ((3, one_way_A), (4, one_way_B)):
                if not one_way:
                    add(first[j] - prev[j], 0, 0,
                        ("element torque continuity", "N m", "T", ph.name, 0))
        for cond in ph.end:
            if cond == "T_A = 0":
                add(last[3], 0, 0, ("element A released at the end of the " + ph.name, "N m",
                                    "T", ph.name, ph.nodes - 1))
            else:
                slip_B = p["k_B"] * (ws * last[0] - p["r_B"] * wos * last[1])
                add(slip_B / ws, 0, 0, ("synchronised with gear B at the end of the "
                                        + ph.name, "rad/s", "w", ph.name, ph.nodes - 1))
        prev = last
        reg += tau
    add(prev[5] - p["a_r"] / As, 0, 0, ("the demanded acceleration at the end, in gear B",
                                        "m/s^2", "a", phases[-1].name, phases[-1].nodes - 1))
    offsets_J = sum(x.numel() for x in xs)
    xs.append(Jv)
    x = ca.vertcat(*xs)
    gv = ca.vertcat(*g)
    nlp = {"x": x, "p": P, "f": Jv + REG * reg, "g": gv}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": 300, "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-9,
            "ipopt.acceptable_tol": 1e-6, "ipopt.acceptable_constr_viol_tol": 1e-8,
            "ipopt.mu_strategy": "adaptive"}
    solver = ca.nlpsol("gearsym_least_jerk", "ipopt", nlp, opts)
    g_fun = ca.Function("g", [x, P], [gv])
    assert offsets_J == int(x.numel()) - 1
    return Problem(solver, g_fun, np.array(lbg, float), np.array(ubg, float), labels, phases,
                    offsets, int(x.numel()))


@dataclass
class JerkResult:
    """The least peak vehicle jerk found (``least_jerk_mps3``, m/s^3; None where no shift
    within the limits was found at any jerk), IPOPT's status, the witness and ``x`` (to
    warm-start a neighbour)."""

    least_jerk_mps3: float | None
    status: str
    iterations: int
    solve_time_s: float
    max_violation: float
    witness: dict | None
    reason: str = ""
    x: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        return {"least_jerk_mps3": self.least_jerk_mps3, "status": self.status,
                "iterations": self.iterations, "solve_time_s": self.solve_time_s,
                "max_violation": self.max_violation, "tolerance": TOL,
                "local_optimum": True, "reason": self.reason, "witness": self.witness}


def _params(sh: Shift, sc: Scenario, motor: Motor, veh: Vehicle, dTdt_max: float) -> dict:
    par = parameters(sh, sc, motor, dTdt_max)
    road = dict(m=veh.m, r_w=veh.r_w, A_f=veh.A_f, C_d=veh.C_d, C_r=veh.C_r, rho=veh.rho,
                g=veh.g, alpha=veh.alpha, v=sc.v0)
    load = vehicle_load.output_torque_affine(**road)  # T_o = T_o0 + (T_o/a_r) a, exact
    F = sh.consts["F"]
    par.update(T_o0=float(load["T_o"]), T_o1=float(load["T_o/a_r"]), a_r=float(sc.a),
               dw_per_a=float(F / veh.r_w), wo_scale=max(abs(sc.w_out0), 1.0),
               a_scale=max(abs(sc.a), 1.0))
    return par


def _bounds(prob: Problem, par: dict, t_tr: float, inertia_max: float,
            J_max: float | None):
    ws, Ts = par["w_scale"], par["T_scale"]
    lbx, ubx = np.full(prob.n_x, -np.inf), np.full(prob.n_x, np.inf)
    for ph, off in zip(prob.phases, prob.offsets):
        lbx[off], ubx[off] = duration_bounds(ph.name, t_tr, inertia_max)
        for k in range(ph.nodes):
            i = off + 1 + NV * k
            lbx[i], ubx[i] = -par["w_max"] / ws, par["w_max"] / ws
            lbx[i + 2], ubx[i + 2] = -par["T_max"] / Ts, par["T_max"] / Ts
    lbx[-1] = 0.0
    if J_max is not None:
        ubx[-1] = J_max / J_SCALE
    return lbx, ubx


def initial_guess(prob: Problem, sh: Shift, sc: Scenario, par: dict, t_tr: float,
           inertia: float) -> np.ndarray:
    """The no-jerk start of :func:`gearsym.numeric.ocp.initial_guess` with the output speed and the
    acceleration of Definition 1 and a jerk bound of 1 m/s^3."""
    from .ocp import NV as NV_OCP
    from .ocp import build_problem as ocp_problem
    from .ocp import initial_guess as ocp_guess

    op = ocp_problem(prob.phases, sh.off_one_way, sh.on_one_way)
    xo = ocp_guess(op, sh, sc, par, t_tr, inertia)
    x = np.zeros(prob.n_x)
    t0 = 0.0
    for off_o, off, ph in zip(op.offsets, prob.offsets, prob.phases):
        tau = xo[off_o]
        x[off] = tau
        for k in range(ph.nodes):
            t = t0 + tau * k / (ph.nodes - 1)
            io, i = off_o + 1 + NV_OCP * k, off + 1 + NV * k
            w, Tm, TA, TB = xo[io:io + 4]
            x[i:i + NV] = (w, (sc.w_out0 + sc.a_out * t) / par["wo_scale"], Tm, TA, TB,
                           sc.a / par["a_scale"])
        t0 += tau
    x[-1] = 0.1
    return x


def solve(sh: Shift, sc: Scenario, motor: Motor, veh: Vehicle,
          t_tr: float = DEFAULT_TRANSFER_TIME, dTdt_max: float = DEFAULT_DTDT_MAX,
          max_sync_time: float | None = None, x0: np.ndarray | None = None,
          J_max: float | None = None) -> JerkResult:
    """The least peak vehicle jerk of a shift of ``sh`` in ``sc`` under the motor's and
    elements' limits (the module's docstring; IPOPT, a local optimum); ``x0`` warm-starts it
    (a neighbour's ``JerkResult.x`` of the same phase structure) and ``J_max`` bounds the
    jerk (m/s^3) from above. Up to three local searches (the warm start, if any, and cold
    ones with a 0.3 s and a 1.5 s inertia phase), the smallest least jerk kept."""
    casadi()
    w_in0 = sh.consts["r_A"] * sc.w_out0
    if abs(w_in0) > motor.w_max or abs(sc.T_m0) > motor.T_avail(abs(w_in0)) * (1 + 1e-9):
        return JerkResult(None, "not started", 0, 0.0, math.inf, None,
                          "the scenario is beyond the motor's limits before the shift")
    phases = phases_of(sh, sc)
    prob = build_problem(phases, sh.off_one_way, sh.on_one_way)
    par = _params(sh, sc, motor, veh, dTdt_max)
    pv = np.array([par[k] for k in _param_names()])
    lbx, ubx = _bounds(prob, par, t_tr, max_sync_time or INERTIA_PHASE_MAX, J_max)
    starts = ([np.clip(x0, lbx, ubx)] if x0 is not None and x0.shape == (prob.n_x,)
              else [])
    starts += [initial_guess(prob, sh, sc, par, t_tr, inertia) for inertia in (0.3, 1.5)]
    elapsed, iterations = 0.0, 0

    def run(lbg: np.ndarray):
        nonlocal elapsed, iterations
        best = None
        for start in starts:
            t = time.process_time()
            sol = prob.solver(x0=start, p=pv, lbx=lbx, ubx=ubx, lbg=lbg, ubg=prob.ubg)
            elapsed += time.process_time() - t
            stats = prob.solver.stats()
            iterations += int(stats.get("iter_count", 0))
            status = str(stats.get("return_status", "unknown"))
            x = np.array(sol["x"]).ravel()
            gv = np.array(prob.g_fun(x, pv)).ravel()
            viol = np.maximum(lbg - gv, gv - prob.ubg)
            viol = np.where(np.isfinite(viol), viol, 0.0)
            box = np.maximum(np.maximum(lbx - x, x - ubx), 0.0)
            max_rel = float(max(viol.max(initial=0.0), box.max(initial=0.0)))
            ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and max_rel <= TOL
            # both local searches run (a warm start alone can end in a worse local optimum
            # than a cold one): the smallest J among those that met every constraint, else
            # the least violation
            key = (not ok, float(x[-1]) if ok else max_rel)
            if best is None or key < best[0]:
                best = (key, ok, status, x, max_rel, viol)
        return best[1:]

    # the demand given back at the end (a = a_r); where gear B cannot carry it, the shift
    # ends at whatever acceleration gear B gives (a <= a_r)
    ok, status, x, max_rel, viol = run(prob.lbg)
    restored = ok
    if not ok:
        lbg = prob.lbg.copy()
        lbg[-1] = -np.inf
        ok2, status2, x2, max_rel2, viol2 = run(lbg)
        if ok2:
            ok, status, x, max_rel, viol = ok2, status2, x2, max_rel2, viol2
    if not ok:
        i = int(np.argmax(viol))
        name, _unit, _key, phase, _k = prob.labels[i]
        reason = (f"IPOPT returned {status} after {iterations} iterations and found no shift "
                  f"within the limits at any jerk; the most violated constraint at its last "
                  f"point is '{name}' in the {phase} (relative {max_rel:.2g}). IPOPT is "
                  "local: evidence, not proof, that none exists.")
        return JerkResult(None, status, iterations, elapsed, max_rel, None, reason, None)
    wit = _witness(prob, x, sh, sc, par)
    wit["demand_restored"] = restored
    J_nodes = float(x[-1] * J_SCALE)  # the NLP's bound, which every step meets to TOL
    back = ("the acceleration is back at the demand in gear B" if restored else
            f"gear B cannot give the demanded {sc.a:.3g} m/s^2 back, so the shift ends at "
            f"{wit['end_accel_mps2']:.3g} m/s^2")
    reason = (f"the smallest peak vehicle jerk IPOPT found is {J_nodes:.4g} m/s^3 (status "
              f"{status}, {iterations} iterations; {back}): a local optimum, so a shift with "
              "this peak jerk exists (the witness) but a smaller one may.")
    return JerkResult(J_nodes, status, iterations, elapsed, max_rel, wit, reason,
                      x if restored else None)


def _witness(prob: Problem, x: np.ndarray, sh: Shift, sc: Scenario, par: dict) -> dict:
    """The shift IPOPT found, SI: phases and at every node the time, motor torque and speed,
    element torques and slips, output speed, vehicle acceleration and wheel load."""
    ws, Ts, wos, As = par["w_scale"], par["T_scale"], par["wo_scale"], par["a_scale"]
    keys = ("t_s", "motor_torque_Nm", "motor_speed_rad_s", "T_A_Nm", "T_B_Nm",
            "output_speed_rad_s", "slip_A_rad_s", "slip_B_rad_s", "accel_mps2",
            "wheel_load_Nm", "phase")
    phases, rows = [], {k: [] for k in keys}
    t0, peak = 0.0, 0.0
    for ph, off in zip(prob.phases, prob.offsets):
        tau = float(x[off])
        phases.append({"name": ph.name, "start_s": t0, "end_s": t0 + tau})
        prev_a = None
        for k in range(ph.nodes):
            t = t0 + tau * k / (ph.nodes - 1)
            i = off + 1 + NV * k
            w, w_out, Tm, TA, TB, a = x[i:i + NV] * (ws, wos, Ts, Ts, Ts, As)
            # the slope of a on each step; a phase of (nearly) zero length, such as an
            # unused hold in gear A, has no slope to speak of (its a is continuous to TOL)
            if prev_a is not None and tau / (ph.nodes - 1) > MIN_STEP:
                peak = max(peak, abs(a - prev_a) / (tau / (ph.nodes - 1)))
            prev_a = a
            for key, value in (("t_s", t), ("motor_torque_Nm", Tm), ("motor_speed_rad_s", w),
                               ("T_A_Nm", TA), ("T_B_Nm", TB), ("output_speed_rad_s", w_out),
                               ("slip_A_rad_s", par["k_A"] * (w - par["r_A"] * w_out)),
                               ("slip_B_rad_s", par["k_B"] * (w - par["r_B"] * w_out)),
                               ("accel_mps2", a),
                               ("wheel_load_Nm", par["T_o0"] + par["T_o1"] * a)):
                rows[key].append(float(value))
            rows["phase"].append(ph.name)
        t0 += tau
    power = [abs(a * b) for a, b in zip(rows["motor_torque_Nm"], rows["motor_speed_rad_s"])]
    return {"source": "least-jerk", "elements": {"A": sh.off, "B": sh.on}, "phases": phases,
            "samples": rows, "peak_jerk_mps3": peak,
            "lowest_accel_mps2": min(rows["accel_mps2"]),
            "end_accel_mps2": rows["accel_mps2"][-1],
            "peak_motor_power_W": max(power),
            "peak_motor_speed_rad_s": max(abs(w) for w in rows["motor_speed_rad_s"]),
            "shift_end_s": phases[-1]["start_s"]}


# ------------------------------------------------------------------ verdict-level use
def least_jerk(sh: Shift, sc: Scenario, motor: Motor, veh: Vehicle, feasible: bool | None,
               t_tr: float = DEFAULT_TRANSFER_TIME, dTdt_max: float = DEFAULT_DTDT_MAX,
               max_sync_time: float | None = None, x0: np.ndarray | None = None
               ) -> JerkResult:
    """``least_jerk_mps3`` of a cell: 0 where the no-jerk verdict is feasible (by
    construction; the optimiser is not run), the oracle's local optimum elsewhere."""
    if feasible:
        return JerkResult(0.0, "feasible: zero by construction", 0, 0.0, 0.0, None,
                          "a no-jerk shift exists, so the least peak jerk is 0 by "
                          "construction (the optimiser is not run).")
    return solve(sh, sc, motor, veh, t_tr, dTdt_max, max_sync_time, x0)


def budget_met(feasible: bool | None, least: float | None, budget: float) -> bool | None:
    """Whether a shift with peak jerk at most ``budget`` (m/s^3) exists: yes where the
    no-jerk verdict is feasible; elsewhere whether the least jerk found is within it (None
    where none was found: no answer)."""
    if feasible:
        return True
    if least is None:
        return None
    return bool(least <= budget * (1 + 1e-9))


def check_budget(budget: float, option: str = "--jerk-budget") -> float:
    """A jerk budget: a finite number >= 0, m/s^3; bad values are a GearsymError (exit 2)."""
    from ..errors import GearsymError

    if isinstance(budget, bool) or not isinstance(budget, (int, float)) or \
            not math.isfinite(budget) or not 0 <= budget <= 1e6:
        raise GearsymError(f"{option} {budget!r}: must be a number of m/s^3 from 0 to 1e6.")
    return float(budget)


def parse_levels(text: str, option: str = "--jerk-levels") -> tuple[float, ...]:
    """Contour levels ``"2,5,10"`` (m/s^3): positive, finite, increasing; else exit 2."""
    from ..errors import GearsymError

    try:
        levels = tuple(float(s) for s in text.split(","))
    except ValueError:
        raise GearsymError(f"{option} {text!r}: expected numbers separated by commas, "
                           "e.g. 2,5,10 (m/s^3).") from None
    if not levels or len(levels) > 12 or not all(math.isfinite(v) and 0 < v <= 1e6
                                                 for v in levels) or \
            any(b <= a for a, b in zip(levels, levels[1:])):
        raise GearsymError(f"{option} {text!r}: expected 1 to 12 increasing positive numbers "
                           "of m/s^3 up to 1e6, e.g. 2,5,10.")
    return levels


def jerk_lines(d: dict, budget: float | None = None, met: bool | None = None) -> list[str]:
    """The least jerk's text lines for ``gearsym check`` from :meth:`JerkResult.to_dict`."""
    least, w = d["least_jerk_mps3"], d.get("witness") or {}
    if least is None:
        out = [f"least peak vehicle jerk: none found ({d['reason']})"]
    elif not w:
        out = ["least peak vehicle jerk: 0 m/s^3 (a no-jerk shift exists; zero by "
               "construction)"]
    else:
        out = [f"least peak vehicle jerk: {least:.4g} m/s^3 (a local optimum: IPOPT "
               f"{d['status']}, {d['iterations']} iterations, {d['solve_time_s']:.2f} s CPU; "
               "a shift with this peak exists, a smaller one may)",
               f"  its acceleration dips to {w['lowest_accel_mps2']:.3f} m/s^2 and "
               + (f"is back at the demand in gear B at {w['phases'][-1]['end_s']:.3f} s"
                  if w["demand_restored"] else
                  f"ends at {w['end_accel_mps2']:.3f} m/s^2 at {w['phases'][-1]['end_s']:.3f} "
                  "s (gear B cannot carry the demand)")
               + f"; peak motor power {w['peak_motor_power_W'] / 1e3:.4g} kW"]
    if budget is not None:
        said = {True: "yes", False: "no", None: "no answer (none found)"}[met]
        out.append(f"a shift with peak jerk at most {budget:g} m/s^3: {said}")
    return out


def grid_least_jerk(sh: Shift, veh: Vehicle, motor: Motor, speed_kmh: np.ndarray,
                    values: np.ndarray, axis: str, feasible: np.ndarray,
                    t_tr: float = DEFAULT_TRANSFER_TIME, max_sync_time: float | None = None,
                    progress: Callable[[int, int], None] | None = None,
                    budget: float | None = None) -> dict[str, np.ndarray]:
    """``least_jerk_mps3`` on a map's grid (shape (speeds, values)): 0 on the feasible cells
    (by construction), the oracle on the others (nan where it found no shift at any jerk),
    row by row (one speed, the acceleration or demand rising), each cell warm-started from
    the previous one of its row; ``jerk_budget_met`` (1, 0, nan) with a ``budget``. Also
    ``least_jerk_cpu_s``, the oracle's CPU time per cell, and ``least_jerk_demand_restored``
    (1: the acceleration is back at the demand in gear B; 0: gear B cannot carry it and the
    shift ends below it; nan: none found)."""
    from ..units import KMH, PERCENT
    from .adapters import scenario

    shape = (len(speed_kmh), len(values))
    least = np.full(shape, np.nan)
    cpu = np.zeros(shape)
    restored = np.where(feasible == 1.0, 1.0, np.nan)
    todo = [(i, j) for i in range(shape[0]) for j in range(shape[1])
            if not feasible[i, j] == 1.0]
    least[feasible == 1.0] = 0.0
    done = 0
    for i in range(shape[0]):
        x0 = None
        for j in range(shape[1]):
            if feasible[i, j] == 1.0:
                x0 = None
                continue
            kw = ({"accel": float(values[j])} if axis == "accel_mps2"
                  else {"dtd": float(values[j]) * PERCENT})
            try:
                sc = scenario(sh, veh, motor, float(speed_kmh[i]) * KMH, **kw)
            except Exception:  # no finite state in gear A: no answer at this cell
                sc = None
            if sc is not None and all(math.isfinite(v) for v in (sc.a, sc.T_o, sc.T_m0,
                                                                   sc.T_A0)):
                r = solve(sh, sc, motor, veh, t_tr, veh.dTdt_max, max_sync_time, x0)
                cpu[i, j] = r.solve_time_s
                if r.least_jerk_mps3 is not None:
                    least[i, j] = r.least_jerk_mps3
                    restored[i, j] = float(r.witness["demand_restored"])
                    x0 = r.x
                else:
                    x0 = None
            done += 1
            if progress is not None:
                progress(done, len(todo))
    out = {"least_jerk_mps3": least, "least_jerk_cpu_s": cpu,
           "least_jerk_demand_restored": restored}
    if budget is not None:
        met = np.where(feasible == 1.0, 1.0, np.where(np.isnan(least), np.nan,
                                                       (least <= budget * (1 + 1e-9)) * 1.0))
        out["jerk_budget_met"] = met
    return out


def attach(v: Verdict, s: Setup, t_tr: float = DEFAULT_TRANSFER_TIME,
           max_sync_time: float | None = None, budget: float | None = None) -> None:
    """Add the least jerk to a verdict ``v`` of :func:`gearsym.numeric.check.check` (or of
    the oracle) at the setup ``s``: JSON ``least_jerk_mps3`` (0 where feasible, by
    construction; null where no shift within the limits was found at any jerk),
    ``least_jerk`` (IPOPT's status, iterations, CPU time, ``local_optimum``, ``reason`` and
    the witness) and, with a ``budget`` (m/s^3), ``jerk_budget_mps3`` and
    ``jerk_budget_met`` (null: no answer); also the constant level of the deciding theorem
    (``least_constant_jerk_mps3``, :mod:`gearsym.numeric.constant_jerk`)."""
    if budget is not None:
        budget = check_budget(budget)
    r = least_jerk(s.shift, s.scenario, s.motor, s.vehicle, v.feasible, t_tr,
                   s.vehicle.dTdt_max, max_sync_time)
    v.values["least_jerk_mps3"] = r.least_jerk_mps3
    v.values["least_jerk"] = r.to_dict()
    constant_jerk.attach(v, s, t_tr, max_sync_time)  # the theorems' constant-level answer
    if budget is not None:
        v.values["jerk_budget_mps3"] = budget
        v.values["jerk_budget_met"] = budget_met(v.feasible, r.least_jerk_mps3, budget)


def text(v: Verdict) -> list[str]:
    """The text lines of ``check --least-jerk`` / ``--jerk-budget`` for a verdict that
    :func:`attach` completed."""
    d = v.values.get("least_jerk")
    if d is None:
        return []
    return (jerk_lines(d, v.values.get("jerk_budget_mps3"), v.values.get("jerk_budget_met"))
            + constant_jerk.text(v))


def map_lines(m: ShiftMap, levels: tuple[float, ...] = DEFAULT_LEVELS,
              budget: float | None = None) -> list[str]:
    """The least-jerk grid of ``gearsym map --least-jerk`` (text): one character a cell,
    ``#`` feasible (0), ``1``.. the first level it is within, ``+`` above the last, ``?``
    none found; then the range and the oracle's CPU time."""
    least = m.fields["least_jerk_mps3"]
    cpu = m.fields["least_jerk_cpu_s"]
    bands = " ".join(f"'{k + 1}' <= {v:g}" for k, v in enumerate(levels))
    unit = "m/s^2" if m.axis == "accel_mps2" else "%"
    out = [f"{m.architecture}, shift {m.shift}: least peak vehicle jerk, m/s^3 ('#' 0: "
           f"no-jerk shift; {bands}; '+' above {levels[-1]:g}; '?' none found); rows: "
           f"{m.axis.split('_')[0]} ({unit}) high to low"]
    step = max(1, len(m.speed_kmh) // 100)
    for j in range(len(m.values) - 1, -1, -1):
        line = ""
        for x in least[::step, j]:
            if x != x:
                line += "?"
            elif x == 0.0:
                line += "#"
            else:
                k = next((k for k, v in enumerate(levels) if x <= v), None)
                line += "+" if k is None else str(k + 1)[-1]
        out.append(f"{m.values[j]:9.3f} {line}")
    solved = least[(least > 0) | np.isnan(least)]
    pos = least[least > 0]
    rng = (f"{pos.min():.3g} to {pos.max():.3g} m/s^3 where no no-jerk shift exists"
           if pos.size else "no positive value")
    out.append(f"least jerk: {rng}; oracle on {solved.size} cells, {cpu.sum():.1f} s CPU "
               f"({cpu.sum() / max(solved.size, 1):.2f} s a cell); a local optimum each")
    below = int(np.sum(m.fields["least_jerk_demand_restored"] == 0.0))
    if below:
        out.append(f"on {below} of them gear B cannot carry the demand: the shift ends below "
                   "the demanded acceleration (the least jerk of the fall to what gear B gives)")
    if budget is not None:
        met = m.fields["jerk_budget_met"]
        out.append(f"a shift with peak jerk at most {budget:g} m/s^3 exists on "
                   f"{int(np.sum(met == 1.0))} of {met.size} cells ({int(np.sum(np.isnan(met)))}"
                   " without an answer)")
    return out
