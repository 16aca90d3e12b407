"""The thin numeric solver: runs the generated modules to decide a no-jerk gearshift.

The link after the generated code (``gearsym.generated``). It never derives anything: every
torque, acceleration and synchronisation coefficient comes from a generated function. The
phase models are affine in the state, so each is sampled once into an affine map before it is
integrated (exact, and cheap inside ``solve_ivp``).

Theorems (paper section 4): 1 (off-going one-way element, upshift), 2 (off-going friction
element, upshift, speed phase then torque transfer), 3 (power-on downshift, synchronisation by
Lambert W), and the braking downshift of scenario 3 (``"regen"``).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from types import ModuleType

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .errors import GearsymError
from .generated import cform
from .generated import vehicle as vehicle_load
from .vehicle import Vehicle

DEFAULT_TRANSFER_TIME = 0.2  # s, t_tr of Theorem 2 (contract default)
KMH = 1 / 3.6  # m/s per km/h


# ------------------------------------------------------------------ generated modules
def load_module(arch: str) -> ModuleType:
    """The generated module of a built-in name, a generated ``.py`` file, or a folder that
    ``gearsym derive`` wrote (holding exactly one architecture module)."""
    from .generated import ARCHITECTURES

    if arch in ARCHITECTURES:
        return importlib.import_module(f"gearsym.generated.{ARCHITECTURES[arch]}")
    path = Path(arch)
    if path.is_dir():
        candidates = sorted(p for p in path.glob("*.py") if p.name != "__init__.py")
        if len(candidates) != 1:
            raise GearsymError(f"{path}: expected one generated architecture module (.py) "
                               f"from `gearsym derive`, found {len(candidates)}.")
        path = candidates[0]
    return _import(path)


def _import(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"gearsym_user_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise GearsymError(f"{path}: not an importable generated module.")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name in ("NAME", "PARAMETERS", "SHIFTS", "GEARS", "ratios", "final_drive"):
        if not hasattr(module, name):
            raise GearsymError(f"{path}: not a gearsym-generated architecture module "
                               f"(no '{name}'); create it with `gearsym derive`.")
    return module


def derive_module(top_path: str) -> ModuleType:
    """Generate the module of a user's topology file into a temporary folder and load it."""
    from . import codegen
    from .topology import load

    top = load(top_path)
    text = codegen.render_numpy(top, f"`gearsym derive {Path(top_path).name} --out DIR`")
    tmp = Path(tempfile.mkdtemp(prefix="gearsym-"))
    path = tmp / f"{codegen.module_name(top.name)}.py"
    path.write_text(text, encoding="utf-8")
    return _import(path)


@cache
def _argnames(fn: Callable) -> tuple[str, ...]:
    return tuple(inspect.signature(fn).parameters)


def call(fn: Callable, *sources: dict) -> dict:
    """Call a generated function, taking each argument by name from ``sources``."""
    merged: dict = {}
    for s in sources:
        merged.update(s)
    return fn(**{a: merged[a] for a in _argnames(fn)})


def affine(fn: Callable, consts: dict, output: str, variables: tuple[str, ...],
           fixed: dict | None = None) -> tuple[float, np.ndarray]:
    """``output`` of a generated function that is affine in ``variables``: (offset, gains)."""
    base = {v: 0.0 for v in variables} | (fixed or {})
    c0 = call(fn, consts, base)[output]
    gains = np.array([call(fn, consts, base | {v: 1.0})[output] - c0 for v in variables])
    return float(c0), gains


# ------------------------------------------------------------------ motor and scenario
@dataclass(frozen=True)
class Motor:
    """Motor limit T_avail(w) = min(T_max, P_max / w) and speed limit w_max (SI)."""

    P_max: float
    T_max: float
    w_max: float

    def T_avail(self, w):
        if isinstance(w, (float, int)):  # the hot path inside the ODE right-hand sides
            return min(self.T_max, self.P_max / w) if w > 0 else self.T_max
        w = np.asarray(w, dtype=float)
        with np.errstate(divide="ignore"):
            out = np.minimum(self.T_max, np.where(w > 0, self.P_max / np.where(w > 0, w, 1),
                                                  self.T_max))
        return out if out.shape else float(out)


@dataclass(frozen=True)
class Shift:
    """One shift of one architecture at given parameter values."""

    arch: str
    name: str
    off: str
    on: str
    off_kind: str
    on_kind: str
    consts: dict[str, float]

    @property
    def upshift(self) -> bool:
        return self.consts["r_A"] > self.consts["r_B"]


@dataclass(frozen=True)
class Scenario:
    """A gearshift scenario: start speed, prescribed acceleration, and what follows (SI).

    ``T_o`` is the wheel load (Definition 1) and ``w_out0``, ``a_out`` the output-shaft speed
    and acceleration of the no-jerk trajectory; ``T_m0`` and ``T_A0`` are the motor and
    off-going torques in gear A at the start, ``dtd`` the driver torque demand (fraction).
    """

    v0: float
    a: float
    T_v: float
    T_o: float
    w_out0: float
    a_out: float
    T_m0: float
    T_A0: float
    dtd: float


def shift_of(module: ModuleType, shift: str, params: dict[str, float]) -> Shift:
    """Resolve ``up``, ``down`` or ``A:B`` and evaluate the shift's constants."""
    if shift in ("up", "down"):
        r = module.ratios(**params)
        forward = sorted((g for g in module.GEARS if r[g] > 0), key=lambda g: -r[g])
        if len(forward) < 2:
            raise GearsymError(f"{module.NAME} has fewer than two forward gears.")
        low, second = forward[0], forward[1]
        shift = f"{low}:{second}" if shift == "up" else f"{second}:{low}"
    if shift not in module.SHIFTS:
        known = ", ".join(module.SHIFTS) or "none"
        raise GearsymError(f"--shift {shift!r}: not a single-transition shift of "
                           f"{module.NAME} (shifts: {known}; or up, down).")
    meta = module.SHIFTS[shift]
    consts = getattr(module, meta["constants"])(**params)
    return Shift(module.NAME, shift, meta["off"], meta["on"], meta["off_kind"],
                 meta["on_kind"], consts)


def scenario(sh: Shift, veh: Vehicle, motor: Motor, speed: float,
             accel: float | None = None, dtd: float | None = None) -> Scenario:
    """A scenario from (speed, acceleration) or (speed, driver torque demand as a fraction).

    For a demand, the acceleration is solved from the model: in gear A the motor torque is
    affine in the acceleration (stuck_A with Definition 1's load), so two evaluations fix it.
    """
    F, r_w = sh.consts["F"], veh.r_w
    road = dict(m=veh.m, r_w=r_w, A_f=veh.A_f, C_d=veh.C_d, C_r=veh.C_r, rho=veh.rho,
                g=veh.g, alpha=veh.alpha, v=speed)
    T_v = vehicle_load.road_load(**road)["T_v"]
    w_out0 = F * speed / r_w

    def in_gear_A(a: float) -> dict:
        T_o = vehicle_load.output_torque(**road, a_r=a)["T_o"]
        return call(cform.stuck_A, sh.consts, {"w_out": w_out0, "dw_out": F * a / r_w,
                                               "T_o": T_o}) | {"T_o": T_o}

    w_in0 = sh.consts["r_A"] * w_out0
    avail = motor.T_avail(w_in0)
    if accel is None:
        if dtd is None:
            raise GearsymError("give the acceleration (--accel) or the demand (--dtd).")
        s0, s1 = in_gear_A(0.0)["T_m"], in_gear_A(1.0)["T_m"]
        accel = (dtd * avail - s0) / (s1 - s0)
    state = in_gear_A(accel)
    return Scenario(speed, accel, T_v, state["T_o"], w_out0, F * accel / r_w, state["T_m"],
                    state["T_A"], state["T_m"] / avail)


# ------------------------------------------------------------------ verdicts
@dataclass
class Verdict:
    """The answer of ``gearsym check`` (contract keys plus details)."""

    architecture: str
    shift: str
    feasible: bool | None
    theorem: str
    reason: str
    values: dict = field(default_factory=dict)
    conditions: dict = field(default_factory=dict)

    def as_json(self) -> dict:
        return {"architecture": self.architecture, "shift": self.shift,
                "feasible": self.feasible, "theorem": self.theorem, "reason": self.reason,
                **self.values, "conditions": self.conditions}


def conditions(sh: Shift) -> dict[str, float]:
    return call(cform.conditions, sh.consts)


def _failed(cond: dict[str, float], names: tuple[str, ...]) -> list[str]:
    return [n for n in names if not cond[n] > 0]


def _no_verdict(v: Verdict, failed: list[str]) -> Verdict:
    v.feasible = None
    v.reason = ("no verdict: the sufficiency proof needs " + "; ".join(
        cform.CONDITIONS[n] for n in failed) + ", which does not hold for this shift.")
    return v


def theorem1_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o, t_tr) -> dict:
    """Theorem 1 over arrays of scenarios: the end of the torque phase at gear-A speed.

    Returns arrays ``feasible`` (power and speed within the motor limits; the sign condition
    is per shift, see :func:`conditions`), ``P_m`` and ``P_limit`` (W), ``T_m`` (N m) and
    ``w_in`` (rad/s).
    """
    w_out = w_out0 + a_out * t_tr
    end = call(cform.theorem1, sh.consts, {"w_out": w_out, "dw_out": a_out, "T_o": T_o})
    w_in = sh.consts["r_A"] * w_out
    avail = motor.T_avail(w_in)
    feasible = (end["T_m"] <= avail) & (w_in <= motor.w_max)
    return {"feasible": feasible, "P_m": end["P_m"], "P_limit": w_in * avail, "T_m": end["T_m"],
            "w_in": w_in}


def theorem3_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o) -> dict:
    """Theorem 3 over arrays of scenarios, from gear-A speed at T_m = T_max.

    Returns arrays ``t_s`` (s, nan where the motor never synchronises), ``w_sync`` (rad/s),
    ``feasible`` (synchronises within the speed limit) and ``torque_limited`` (the closed
    form's premise T_max w <= P_max holds up to synchronisation).
    """
    # The coefficients are affine in the scenario: sample them once, then apply to arrays.
    names = ("w_out0", "a_out", "T_o")
    fixed = {"T_m": motor.T_max}
    r_A = sh.consts["r_A"]

    def sampled(**state):
        return call(cform.sync_coefficients, sh.consts, fixed,
                    {**state, "w_in0": r_A * state["w_out0"]})

    base = sampled(**{n: 0.0 for n in names})
    gains = {n: sampled(**{m: float(m == n) for m in names}) for n in names}
    values = {"w_out0": w_out0, "a_out": a_out, "T_o": T_o}
    co = {c: base[c] + sum((gains[n][c] - base[c]) * values[n] for n in names)
          for c in ("c0", "c1", "c2")}
    co["k"] = base["k"] + 0 * co["c0"]
    t_s = cform.sync_time(co["c0"], co["c1"], co["c2"], co["k"])
    w_sync = sh.consts["r_B"] * (w_out0 + a_out * t_s)
    with np.errstate(invalid="ignore"):
        feasible = np.isfinite(t_s) & (w_sync <= motor.w_max)
        torque_limited = ~np.isfinite(t_s) | (motor.T_max * w_sync <= motor.P_max)
        admissible = ~np.isfinite(t_s) | _brakes_along(sh, motor, co, w_out0, a_out, T_o, t_s)
    return {"t_s": t_s, "w_sync": w_sync, "feasible": feasible,
            "torque_limited": torque_limited, "admissible": admissible, "coefficients": co}


def _brakes_along(sh: Shift, motor: Motor, co: dict, w_out0, a_out, T_o, t_s):
    """Whether the slipping off-going friction element only brakes (its torque has the sign
    of its slip) along the closed-form inertia phase at T_max, on [0, t_s].

    On the closed form w_in(t) = r_B w_out(t) + c0 + c1 t + c2 exp(-k t), and the off-going
    torque of ``open_B`` is affine in w_in and w_out, so sign * T_A(t) = A + B t + C exp(-k t),
    whose minimum on [0, t_s] is at an end or at its one stationary point.
    """
    r_B = sh.consts["r_B"]
    sign = np.sign(sh.consts["k_A"])  # w_in rises above gear-A speed: slip has sign(k_A)
    T0, g = affine(cform.open_B, sh.consts, "T_A", ("w_in", "w_out", "T_m"), {"dw_out": 0.0,
                                                                              "T_o": 0.0})
    gd = affine(cform.open_B, sh.consts, "T_A", ("dw_out", "T_o"),
                {"w_in": 0.0, "w_out": 0.0, "T_m": 0.0})[1]
    k = co["k"]
    A = sign * (T0 + g[0] * (r_B * w_out0 + co["c0"]) + g[1] * w_out0 + g[2] * motor.T_max
                + gd[0] * a_out + gd[1] * T_o)
    B = sign * (g[0] * (r_B * a_out + co["c1"]) + g[1] * a_out)
    C = sign * g[0] * co["c2"]

    def value(t):
        return A + B * t + C * np.exp(-k * t)

    with np.errstate(all="ignore"):
        ratio = B / (k * C)
        t_star = np.where(ratio > 0, -np.log(np.where(ratio > 0, ratio, 1.0)) / k, 0.0)
        t_star = np.clip(t_star, 0.0, np.where(np.isfinite(t_s), t_s, 0.0))
        tol = -1e-9 * (1 + np.abs(A))
        ends = np.where(np.isfinite(t_s), np.minimum(value(0.0), value(t_s)), value(0.0))
        return np.minimum(ends, value(t_star)) >= tol


def theorem1(sh: Shift, sc: Scenario, motor: Motor, t_tr: float) -> Verdict:
    """Theorem 1: P_m(t_tr) <= the motor limit (Eq:Pttr, planetary adaptation)."""
    v = Verdict(sh.arch, sh.name, None, "1", "")
    cond = conditions(sh)
    v.conditions = cond
    b = theorem1_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, t_tr)
    end, w_in, limit = {"P_m": b["P_m"], "T_m": b["T_m"]}, b["w_in"], b["P_limit"]
    v.values = {"required_power_W": end["P_m"], "power_limit_W": limit,
                "required_torque_Nm": end["T_m"], "motor_speed_rad_s": w_in}
    failed = _failed(cond, ("power_peaks_at_release",))
    if sh.consts["k_A"] <= 0:
        return _orientation(v, sh)
    if failed:
        return _no_verdict(v, failed)
    over_speed = w_in > motor.w_max
    v.feasible = bool(b["feasible"])
    if over_speed:
        v.reason = (f"the motor would exceed its speed limit ({w_in:.1f} > "
                    f"{motor.w_max:.1f} rad/s) at the end of the torque phase.")
    elif v.feasible:
        v.reason = (f"the off-going element is one-way, so the torque phase runs at gear-"
                    f"{sh.name.split(':')[0]} speed; it needs {end['P_m'] / 1e3:.1f} kW at "
                    f"its end, within the motor's {limit / 1e3:.1f} kW.")
    else:
        v.reason = (f"the off-going element is one-way, so the torque phase runs at gear-"
                    f"{sh.name.split(':')[0]} speed; it needs {end['P_m'] / 1e3:.1f} kW at "
                    f"its end, above the motor's {limit / 1e3:.1f} kW: jerk is unavoidable.")
    return v


def _orientation(v: Verdict, sh: Shift) -> Verdict:
    v.feasible = None
    v.reason = (f"no verdict: the one-way element {sh.off} does not freewheel when the input "
                "slows below gear-A speed (slip gain k_A <= 0), so Theorem 1's torque phase "
                "does not apply.")
    return v


# ------------------------------------------------------------------ Theorem 2
@dataclass(frozen=True)
class Theorem2Model:
    """Affine phase maps of one shift and scenario, sampled from the generated functions.

    Speed phase (T_B = 0): w_in' = a0 + a_w w_in + a_o w_out + a_T T_m, and the off-going
    torque T_A = b0 + b_w w_in + b_o w_out + b_T T_m that keeps the output on its no-jerk
    trajectory. Torque phase: w_in' = c0 + c_w w_in + c_o w_out + c_T T_m + c_A T_A.
    """

    sh: Shift
    sc: Scenario
    motor: Motor
    ramp_rate: float  # largest dT_m/dt the clutch torque-rate limit allows, N m/s
    speed: tuple[float, np.ndarray]
    torque_A: tuple[float, np.ndarray]
    transfer: tuple[float, np.ndarray]

    def w_out(self, t):
        return self.sc.w_out0 + self.sc.a_out * t

    def T_m(self, t, w):
        if math.isinf(self.ramp_rate):  # uncoupled (C5 = 0): the motor torque may jump
            return self.motor.T_avail(w)
        return min(self.sc.T_m0 + self.ramp_rate * t, self.motor.T_avail(w))

    def dw_speed(self, t, w):
        c0, g = self.speed
        return c0 + g[0] * w + g[1] * self.w_out(t) + g[2] * self.T_m(t, w)

    def T_A(self, t, w):
        c0, g = self.torque_A
        return c0 + g[0] * w + g[1] * self.w_out(t) + g[2] * self.T_m(t, w)

    def dw_transfer(self, t, w, T_A):
        c0, g = self.transfer
        return c0 + g[0] * w + g[1] * self.w_out(t) + g[2] * self.T_m(t, w) + g[3] * T_A

    def delta(self, t, w):
        return w - self.sh.consts["r_A"] * self.w_out(t)


def theorem2_model(sh: Shift, sc: Scenario, motor: Motor, dTdt_max: float) -> Theorem2Model:
    fixed = {"dw_out": sc.a_out, "T_o": sc.T_o}
    speed = affine(cform.open_B, sh.consts, "dw_in", ("w_in", "w_out", "T_m"), fixed)
    torque_A = affine(cform.open_B, sh.consts, "T_A", ("w_in", "w_out", "T_m"), fixed)
    transfer = affine(cform.transfer, sh.consts, "dw_in", ("w_in", "w_out", "T_m", "T_A"),
                      fixed)
    # In the speed phase T_A follows T_m with gain dT_A/dT_m (-C5/C7): a motor torque step
    # would be a clutch torque step (section 4.2.2), so T_m ramps within the rate limit.
    gain = abs(torque_A[1][2])
    ramp = math.inf if gain < 1e-12 else dTdt_max / gain
    return Theorem2Model(sh, sc, motor, ramp, speed, torque_A, transfer)


def _speed_phase(m: Theorem2Model, target: float | None, t_max: float = 20.0):
    """Integrate the speed phase from gear-A speed until Delta_M = target, the motor speed
    limit, or Delta_M stops growing. Returns (t1, w_in(t1), reason)."""
    w0 = m.sh.consts["r_A"] * m.sc.w_out0

    def rhs(t, y):
        return [m.dw_speed(t, y[0])]

    def reach(t, y):
        return m.delta(t, y[0]) - target

    def limit(t, y):
        return y[0] - m.motor.w_max

    def stall(t, y):  # d(Delta_M)/dt = 0 after the start
        return m.dw_speed(t, y[0]) - m.sh.consts["r_A"] * m.sc.a_out if t > 1e-9 else 1.0

    events = [limit, stall] + ([reach] if target is not None else [])
    for e in events:
        e.terminal = True
    limit.direction, stall.direction = 1, -1
    if target is not None:
        reach.direction = 1
        if target <= 0:
            return 0.0, w0, "target"
    sol = solve_ivp(rhs, (0.0, t_max), [w0], events=events, rtol=1e-9, atol=1e-9,
                    max_step=0.05)
    names = ["speed limit", "stall"] + (["target"] if target is not None else [])
    for name, te, ye in zip(names, sol.t_events, sol.y_events):
        if len(te):
            return float(te[0]), float(ye[0][0]), name
    return float(sol.t[-1]), float(sol.y[0, -1]), "time"


def _transfer_phase(m: Theorem2Model, t1: float, w1: float, t_tr: float) -> tuple[float, float]:
    """Torque transfer of duration t_tr from (t1, w1), T_A ramped linearly to zero.
    Returns (Delta_S, smallest Delta_M during the transfer)."""
    T_A1 = m.T_A(t1, w1)

    def rhs(t, y):
        return [m.dw_transfer(t, y[0], T_A1 * (1 - (t - t1) / t_tr))]

    sol = solve_ivp(rhs, (t1, t1 + t_tr), [w1], rtol=1e-9, atol=1e-9, dense_output=True,
                    max_step=t_tr / 20)
    ts = np.linspace(t1, t1 + t_tr, 41)
    deltas = m.delta(ts, sol.sol(ts)[0])
    return float(deltas[-1]), float(deltas.min())


def delta_s(m: Theorem2Model, delta_m: float, t_tr: float) -> tuple[float, float]:
    """(Delta_S, smallest Delta_M during the transfer) for a torque transfer started at
    Delta_M (Theorem 2). No jerk needs the smallest to stay >= 0: the off-going element must
    not reverse its torque."""
    t1, w1, _ = _speed_phase(m, delta_m)
    return _transfer_phase(m, t1, w1, t_tr)


def theorem2_search(m: Theorem2Model, t_tr: float, samples: int = 17):
    """The largest reachable Delta_M and the smallest sufficient one (Theorem 2).

    Delta_S is not monotone in Delta_M where the speed phase stalls (the last rad/s take long
    while the output speeds up and the power-limited torque falls), so every reachable
    Delta_M counts: the transfer's smallest Delta_M is sampled on ``samples`` points of
    [0, Delta_M_max] and the first sufficient one refined by brentq. The speed phase is
    integrated once (dense output); each candidate transfer starts from it.
    Returns (Delta_M_max, Delta_M_required or None, Delta_S from Delta_M_max, speed-phase
    duration, what ended it).
    """
    t_max, w_max, stop = _speed_phase(m, None)
    dm_max = max(m.delta(t_max, w_max), 0.0)
    tol = 1e-9 * (1 + abs(dm_max))
    w0 = m.sh.consts["r_A"] * m.sc.w_out0
    if t_max > 0:
        dense = solve_ivp(lambda t, y: [m.dw_speed(t, y[0])], (0.0, t_max), [w0],
                          dense_output=True, rtol=1e-9, atol=1e-9, max_step=0.05).sol
    else:
        def dense(t):
            return np.array([w0])

    def start(x: float) -> tuple[float, float]:  # first time the speed phase reaches x
        if x <= 0 or t_max <= 0:
            return 0.0, w0
        if x >= dm_max:
            return t_max, w_max
        t1 = brentq(lambda t: m.delta(t, dense(t)[0]) - x, 0.0, t_max, xtol=1e-12)
        return t1, float(dense(t1)[0])

    def low(x: float) -> float:
        return _transfer_phase(m, *start(x), t_tr)[1]

    ds_max = _transfer_phase(m, t_max, w_max, t_tr)[0]
    xs = np.linspace(0.0, dm_max, samples) if dm_max > 0 else np.zeros(1)
    lows = [low(x) for x in xs]
    first = next((i for i, lo in enumerate(lows) if lo >= -tol), None)
    if first is None:
        required = None
    elif first == 0:
        required = 0.0
    else:
        required = brentq(low, xs[first - 1], xs[first], xtol=1e-4)
    return dm_max, required, ds_max, t_max, stop


def theorem2(sh: Shift, sc: Scenario, motor: Motor, t_tr: float, dTdt_max: float) -> Verdict:
    """Theorem 2: exists Delta_M >= 0 reachable at the motor limit with Delta_S >= 0."""
    v = Verdict(sh.arch, sh.name, None, "2", "")
    cond = conditions(sh)
    v.conditions = cond
    if sc.T_A0 * sh.consts["k_A"] <= 0:
        v.reason = ("no verdict: the off-going element would have to slip against its torque "
                    "to raise the motor speed (sign of T_A k_A), outside Theorem 2's strategy.")
        return v
    failed = _failed(cond, ("transfer_slows_input", "motor_drives_input_B_open"))
    if failed:
        return _no_verdict(v, failed)
    m = theorem2_model(sh, sc, motor, dTdt_max)
    dm_max, required, ds_max, t_max, stop = theorem2_search(m, t_tr)
    v.feasible = required is not None
    v.values = {"delta_m_max_rad_s": dm_max, "delta_m_required_rad_s": required,
                "delta_s_rad_s": ds_max, "speed_phase_s": t_max,
                "speed_phase_end": stop, "motor_ramp_rate_Nm_s": m.ramp_rate,
                "transfer_time_s": t_tr}
    why = {"speed limit": "the motor speed limit", "stall": "Delta_M stops growing",
           "time": "the integration horizon"}[stop]
    if v.feasible:
        v.reason = (f"raising the motor speed at the motor limit reaches Delta_M = "
                    f"{dm_max:.1f} rad/s ({why}); a {t_tr:g} s torque transfer started from "
                    f"Delta_M = {required:.1f} rad/s (the smallest that suffices) ends with "
                    "Delta_S >= 0.")
    else:
        v.reason = (f"at the motor limit Delta_M reaches only {dm_max:.1f} rad/s ({why}); a "
                    f"{t_tr:g} s torque transfer from any reachable Delta_M reverses the "
                    f"off-going torque (from the largest it ends at Delta_S = {ds_max:.1f} "
                    "rad/s): jerk is unavoidable.")
    return v


# ------------------------------------------------------------------ Theorem 3
def theorem3(sh: Shift, sc: Scenario, motor: Motor,
             max_sync_time: float | None = None) -> Verdict:
    """Theorem 3: the inertia phase at T_max synchronises (Eq:thm3adapt, Lambert W)."""
    v = Verdict(sh.arch, sh.name, None, "3", "")
    cond = conditions(sh)
    v.conditions = cond
    failed = _failed(cond, ("motor_drives_input_B_open", "early_on_coming_slows_input"))
    if failed:
        return _no_verdict(v, failed)
    b = theorem3_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o)
    co = b["coefficients"]
    t_s = None if not np.isfinite(b["t_s"]) else float(b["t_s"])
    v.values = {"sync_time_s": t_s}
    if t_s is not None:
        f = lambda t: co["c0"] + co["c1"] * t + co["c2"] * math.exp(-co["k"] * t)  # noqa: E731
        lo = 0.0 if f(0.0) != 0 else 1e-12
        try:  # the cross-check of the Lambert W branch: the first sign change of f
            v.values["sync_time_brentq_s"] = brentq(f, lo, t_s * (1 + 1e-9) + 1e-12,
                                                    xtol=1e-12)
        except ValueError:
            v.values["sync_time_brentq_s"] = None
    if t_s is None:
        v.feasible = False
        v.reason = ("at the torque limit the motor never reaches gear-B speed while the output "
                    "follows the no-jerk trajectory: no no-jerk downshift.")
        return v
    w_sync = float(b["w_sync"])
    v.values["sync_speed_rad_s"] = w_sync
    adapted = None if bool(b["admissible"]) else _held_torque_sync(sh, sc, motor)
    if adapted is not None:  # T_m = T_max would make the friction element drive
        t_s, T_m_used = adapted
        v.values.update({"sync_time_closed_form_s": v.values["sync_time_s"],
                         "sync_time_s": t_s, "motor_torque_limited_to_Nm": T_m_used})
        v.values.pop("sync_time_brentq_s", None)
        if t_s is None:
            v.feasible = False
            v.reason = ("at T_max the off-going element would have to drive the input, which "
                        "a friction element cannot; with the motor torque held where it only "
                        "brakes, the motor never synchronises: no no-jerk downshift.")
            return v
        w_sync = sh.consts["r_B"] * (sc.w_out0 + sc.a_out * t_s)
        v.values["sync_speed_rad_s"] = w_sync
    if w_sync > motor.w_max:
        v.feasible = False
        v.reason = (f"the motor would synchronise only above its speed limit "
                    f"({w_sync:.1f} > {motor.w_max:.1f} rad/s).")
    elif motor.T_max * w_sync > motor.P_max:
        v.reason = (f"no verdict: the motor leaves the torque-limited region before "
                    f"synchronising (T_max w = {motor.T_max * w_sync / 1e3:.1f} kW > P_max), "
                    "so Theorem 3's closed form does not apply.")
    elif max_sync_time is not None and t_s > max_sync_time:
        v.feasible = False
        v.reason = f"the motor synchronises after {t_s:.3f} s, longer than {max_sync_time} s."
    else:
        v.feasible = True
        v.reason = (f"at the torque limit the motor synchronises with gear "
                    f"{sh.name.split(':')[1]} after t_s = {t_s:.3f} s.")
        if adapted is not None:
            v.reason = (f"the motor synchronises with gear {sh.name.split(':')[1]} after "
                        f"t_s = {t_s:.3f} s, with its torque held below T_max where the "
                        "off-going friction element would otherwise have to drive the input "
                        "(coupled model, beyond the paper's closed form).")
    return v


def _held_torque_sync(sh: Shift, sc: Scenario, motor: Motor):
    """Theorem 3's inertia phase on a coupled model where T_m = T_max would make the off-going
    friction element carry torque against its slip (drive instead of brake; see
    ``theorem3_batch``'s ``admissible``): the best admissible motor torque is the one that
    brings that torque to zero, and the inertia phase is integrated numerically. Returns
    None where the motor torque does not move the off-going torque, else (t_s or None, the
    motor torque used at the start)."""
    k_A, r_A, r_B = sh.consts["k_A"], sh.consts["r_A"], sh.consts["r_B"]
    fixed = {"dw_out": sc.a_out, "T_o": sc.T_o}
    c0, g = affine(cform.open_B, sh.consts, "T_A", ("w_in", "w_out", "T_m"), fixed)
    d0, h = affine(cform.open_B, sh.consts, "dw_in", ("w_in", "w_out", "T_m"), fixed)

    def w_out(t):
        return sc.w_out0 + sc.a_out * t

    def T_A(t, w, T_m):
        return c0 + g[0] * w + g[1] * w_out(t) + g[2] * T_m

    sign = np.sign(k_A)  # slip_A = k_A (w_in - r_A w_out) and w_in rises above gear-A speed
    if g[2] == 0:
        return None

    def T_m_of(t, wi):
        best = motor.T_max
        if sign * T_A(t, wi, best) < 0:
            best = best - T_A(t, wi, best) / g[2]  # the torque that zeroes T_A
        return min(best, motor.T_avail(wi))

    def rhs(t, y):
        return [d0 + h[0] * y[0] + h[1] * w_out(t) + h[2] * T_m_of(t, y[0])]

    def sync(t, y):
        return y[0] - r_B * w_out(t)
    sync.terminal, sync.direction = True, 1

    sol = solve_ivp(rhs, (0.0, 60.0), [r_A * sc.w_out0], events=[sync], rtol=1e-10,
                    atol=1e-9, max_step=0.01)
    t_new = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    return t_new, T_m_of(0.0, r_A * sc.w_out0)


# ------------------------------------------------------------------ braking (scenario 3)
def regen(sh: Shift, sc: Scenario, motor: Motor) -> Verdict:
    """Scenario 3: with the motor braking, a one-way element cannot carry the negative
    torque; friction elements are not limited (section 3.2, Table 4)."""
    v = Verdict(sh.arch, sh.name, None, "regen", "")
    end = call(cform.stuck_B, sh.consts, {"w_out": sc.w_out0, "dw_out": sc.a_out,
                                          "T_o": sc.T_o})
    v.values = {"off_going_torque_Nm": sc.T_A0, "on_coming_torque_Nm": end["T_B"],
                "motor_torque_Nm": sc.T_m0}
    bad = [(sh.off, sc.T_A0) if sh.off_kind.startswith("one-way") and sc.T_A0 < 0 else None,
           (sh.on, end["T_B"]) if sh.on_kind.startswith("one-way") and end["T_B"] < 0
           else None]
    bad = [b for b in bad if b]
    if bad:
        v.feasible = False
        v.reason = (f"the motor brakes, so {bad[0][0]} would have to carry "
                    f"{bad[0][1]:.1f} N m; a one-way element carries no negative torque: "
                    "no no-jerk shift is possible.")
    else:
        v.feasible = True
        v.reason = ("the motor brakes and every element that carries torque is a friction "
                    "element; motor and clutch limits do not restrict this shift "
                    "(paper, scenario 3).")
    return v


def check(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
          dTdt_max: float = 20000.0, max_sync_time: float | None = None) -> Verdict:
    """Pick the theorem that decides this shift in this scenario, and apply it."""
    if sc.T_m0 < 0:
        v = regen(sh, sc, motor)
    elif sh.upshift:
        v = (theorem1(sh, sc, motor, t_tr) if sh.off_kind.startswith("one-way")
             else theorem2(sh, sc, motor, t_tr, dTdt_max))
    else:
        v = theorem3(sh, sc, motor, max_sync_time)
    w_in0 = sh.consts["r_A"] * sc.w_out0
    v.values = {**v.values, "scenario": {
        "speed_kmh": sc.v0 / KMH, "accel_mps2": sc.a, "dtd_percent": 100 * sc.dtd,
        "wheel_load_Nm": sc.T_o, "road_load_Nm": sc.T_v, "motor_speed_rad_s": w_in0,
        "motor_torque_Nm": sc.T_m0, "motor_torque_available_Nm": motor.T_avail(w_in0)}}
    if w_in0 > motor.w_max:
        v.feasible = False
        v.reason = (f"the motor would already exceed its speed limit in gear "
                    f"{sh.name.split(':')[0]} ({w_in0:.1f} > {motor.w_max:.1f} rad/s).")
    elif sc.dtd > 1 + 1e-9:
        v.feasible = False
        v.reason = (f"the scenario needs {100 * sc.dtd:.0f} % of the motor torque available "
                    "before the shift starts.")
    return v
