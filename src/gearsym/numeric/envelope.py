"""The verdict of ``check`` on every point of a grid over the operating envelope, batched.

Each cell is what :func:`.check.check` decides at that point (same theorem, same premises,
same figures within the batch solvers' tolerance), read from the batch functions that
``check`` itself decides with: the regen shift (:func:`.regen.regen_batch`), Theorem 1
(:func:`.theorem1.theorem1_batch`, its ``applies``), Theorem 2 (:mod:`.theorem2_batch`) and
Theorem 3 (:func:`.theorem3.theorem3_batch`, its ``feasible``, ``no_verdict`` and
``drives``, the held-torque law included). On top of the
verdict each cell names the limit that decides it (``binding``) and how far it is from it
(``margin``, in that limit's unit, ``margin_unit``; > 0 on the feasible side).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import GearsymError
from ..units import KMH, PERCENT
from . import theorem2, theorem2_batch
from .adapters import conditions, failed_conditions, scenario
from .check import braking, driving_theorem, friction_needed, input_backwards
from .gear_b import gear_B_batch, never_carries, one_way_locks
from .inertia_b import inertia_after
from .one_way_idle import first_lock, idle_locks, idle_one_way, locks_above_gear_A
from .regen import regen_batch
from .theorem1 import theorem1_batch, theorem1_inertia
from .theorem3 import PREMISES, theorem3_batch
from .types import DEFAULT_DTDT_MAX, Motor, Scenario, Shift
from .vehicle import Vehicle

#: What ``binding`` may say: the limit that decides a cell.
BINDINGS = {
    "none": "feasible: no limit binds (margin: the slack of the theorem's criterion)",
    "motor power": "the motor power limit P_max",
    "motor torque": "the motor torque limit T_max",
    "motor speed": "the motor speed limit n_max",
    "delta_s < 0 after the transfer": "Theorem 2: every reachable Delta_M ends the best "
                                      "admissible torque transfer (or the linear ramp) with "
                                      "the off-going torque reversed",
    "never synchronises": "Theorem 3: the motor never reaches gear-B speed",
    "off-going element would have to drive": "the friction element would have to drive "
                                             "instead of brake (a premise of the strategy)",
    "one-way element would carry negative torque": "regen: a one-way element cannot brake",
    "demand over 100 %": "the scenario needs more than the motor torque available",
    "one-way element locks in a gear": "the other gear's one-way element would slip the "
                                       "way it cannot in gear A or B (it locks instead)",
    "one-way element of neither gear locks": "a one-way element the shift engages in "
                                             "neither gear would slip the way it cannot at "
                                             "gear-A or gear-B speed (it locks instead)",
    "one-way element locks in the speed phase": "Theorem 2: a one-way element of neither "
                                                "gear would lock with the input Delta_M "
                                                "above gear-A speed at the transfer's start",
    "sync time": "Theorem 3: synchronisation slower than --max-sync-time",
    "premise": "a sign condition of the theorem's proof fails for this shift (or the element "
               "it makes carry torque while slipping is a one-way one), or for this "
               "cell Theorem 3's early_on_coming_slows_held_input (no verdict)",
    "gear B cannot carry the demand": "the motor's torque, power or speed limit in gear B at "
                                      "the end of the shift",
    "torque-rate limit": "Theorem 2: within dTdt_max the off-going torque cannot fall to zero "
                         "inside the transfer window t_tr (no admissible transfer)",
    "on-coming element would have to drive": "regen: the slipping on-coming friction element "
                                             "would have to drive instead of brake",
    "clutch torque rate": "regen: the torque phase over the clutch torque-rate limit dTdt_max",
    "not decided": "Theorem 3 or the regen downshift: the inertia phase's integration spent "
                   "its step budget (a stiff phase) without reaching an end (no verdict)",
}

IDLE_LOCKS = "one-way element of neither gear locks"

#: The per-cell figures of a map (NumPy arrays, nan where a figure does not apply).
FIGURES = ("margin", "accel_mps2", "dtd_percent", "motor_torque_Nm", "required_power_W",
           "power_limit_W", "delta_m_max_rad_s", "delta_m_required_rad_s", "delta_s_rad_s",
           "sync_time_s", "transfer_start_s", "transfer_duration_s", "shift_end_s",
           "inertia_duration_s")
CHUNK = 16384  # points per batch: memory stays at the grid's outputs plus one chunk


def parse_range(text: str, option: str) -> np.ndarray:
    """``LO:HI:N``: N evenly spaced values from LO to HI, both included (N = 1: LO, LO = HI)."""
    parts = str(text).split(":")
    if len(parts) != 3:
        raise GearsymError(f"{option} {text!r}: expected LO:HI:N (e.g. 0:120:61).")
    try:
        lo, hi = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise GearsymError(f"{option} {text!r}: LO and HI must be numbers and N a whole "
                           "number.") from None
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise GearsymError(f"{option} {text!r}: LO and HI must be finite.")
    if n < 1:
        raise GearsymError(f"{option} {text!r}: N must be at least 1.")
    if hi < lo:
        raise GearsymError(f"{option} {text!r}: HI ({hi:g}) is below LO ({lo:g}).")
    if n == 1 and hi != lo:
        raise GearsymError(f"{option} {text!r}: one point (N = 1) needs LO = HI.")
    # The decimal values asked for (0.3, not linspace's 0.30000000000000004), each within
    # a few ulps of linspace's.
    return np.array([float(f"{x:.15g}") for x in np.linspace(lo, hi, n)])


@dataclass(frozen=True)
class Cells:
    """Batched verdicts of one shift over flat arrays of points."""

    feasible: np.ndarray  # float: 1 feasible, 0 not, nan no verdict
    theorem: np.ndarray  # str
    binding: np.ndarray  # str
    margin_unit: np.ndarray  # str
    figures: dict[str, np.ndarray]


def _empty(n: int) -> dict:
    return {"feasible": np.full(n, np.nan), "theorem": np.full(n, "", dtype="<U5"),
            "binding": np.full(n, "none", dtype="<U44"),
            "margin_unit": np.full(n, "", dtype="<U8"),
            **{k: np.full(n, np.nan) for k in FIGURES}}


def _set(out: dict, where: np.ndarray, **fields) -> None:
    for k, v in fields.items():
        out[k][where] = v[where] if isinstance(v, np.ndarray) and v.shape == where.shape else v


def verdicts(sh: Shift, veh: Vehicle, motor: Motor, speed, accel=None, dtd=None,
             t_tr: float = 0.2, max_sync_time: float | None = None,
             figures: bool = True, transfer_profile: str = "rate-limited",
             inertia: bool = True) -> Cells:
    """``check``'s verdict at every point (speed m/s, acceleration m/s^2 or demand as a
    fraction; flat arrays of one length), with the deciding limit and its margin. Without
    ``figures`` Theorem 2's smallest sufficient Delta_M is not refined (verdicts only);
    ``transfer_profile`` is Theorem 2's torque transfer (``check``'s). Without ``inertia``
    Theorem 1 judges gear B at t_tr (its closed-form part, which :mod:`.boundary` splits
    the acceleration on; not check's verdict)."""
    speed = np.asarray(speed, float)
    n = speed.size
    sc = scenario(sh, veh, motor, speed, accel=None if accel is None else np.asarray(accel, float),
                  dtd=None if dtd is None else np.asarray(dtd, float))
    sc = Scenario(*(np.broadcast_to(np.asarray(getattr(sc, f), float), (n,))
                    for f in Scenario.__dataclass_fields__))
    out = _empty(n)
    out["accel_mps2"][:] = sc.a
    out["dtd_percent"][:] = sc.dtd / PERCENT
    out["motor_torque_Nm"][:] = sc.T_m0
    regen = braking(sh, sc.T_m0, sc.T_A0)  # check's theorem_for, for every point
    which = driving_theorem(sh)  # theorem_for where the shift is not a braking one
    out["theorem"][:] = np.where(regen, "regen", which)
    if regen.any():
        _regen(out, sh, sc, motor, regen, t_tr, veh.dTdt_max, max_sync_time)
    rest = ~regen
    if rest.any():
        theorem1_cells = functools.partial(_theorem1, inertia=inertia)
        theorem2_cells = functools.partial(_theorem2, profile=transfer_profile)
        {"1": theorem1_cells, "2": theorem2_cells, "3": _theorem3}[which](
            out, sh, sc, veh, motor, rest, t_tr, max_sync_time, figures)
        if friction_needed(sh, which) is not None:  # check's no verdict
            _set(out, rest, feasible=np.nan, binding="premise", margin=np.nan,
                 margin_unit="")
    back = input_backwards(sh, sc.w_out0, sc.a_out)
    _set(out, back, feasible=np.nan, binding="premise", margin=np.nan, margin_unit="")
    if rest.any():
        _gear_B(out, sh, sc, motor, rest, which, t_tr)
    _pre_shift(out, sh, sc, motor)
    return Cells(out.pop("feasible"), out.pop("theorem"), out.pop("binding"),
                 out.pop("margin_unit"), out)


def _regen(out, sh: Shift, sc: Scenario, motor: Motor, m: np.ndarray, t_tr: float = 0.2,
           dTdt_max: float = DEFAULT_DTDT_MAX, max_sync_time: float | None = None) -> None:
    """The regen cells, decided by :func:`.regen.regen_batch` (``check``'s own premises)."""
    b = regen_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, sc.T_m0, sc.T_A0, t_tr, dTdt_max,
                    max_sync_time)
    if "cause" in b:  # a forward braking downshift, judged along its construction
        _regen_downshift(out, motor, m, b)
        return
    bad = m & (b["one_way"] < 0)
    _set(out, bad, feasible=0.0, binding="one-way element would carry negative torque",
         margin=b["one_way"], margin_unit="N m")
    locks = m & ~bad & b["one_way_locks"]  # a braking upshift's one-way element never lets go
    _set(out, locks, feasible=0.0, binding="one-way element would carry negative torque")
    rest = m & ~bad & ~locks
    stops = rest & b["stops"]  # the vehicle stops before the braking upshift ends
    _set(out, stops, feasible=0.0, binding="never synchronises")
    rest = rest & ~stops
    for g in ("A", "B"):  # check's order: gear A's limits first, then gear B's
        x = b[g]
        fast = rest & x["over_speed"]
        _set(out, fast, feasible=0.0, binding="motor speed", margin=motor.w_max - x["w"],
             margin_unit="rad/s")
        rest = rest & ~fast
    slack = np.minimum(b["A"]["avail"] - np.abs(b["A"]["T_m"]),
                       b["B"]["avail"] - np.abs(b["B"]["T_m"]))
    for g in ("A", "B"):
        x = b[g]
        over = rest & x["over_torque"]
        power = x["avail"] < motor.T_max  # past the corner speed: P_max binds
        _set(out, over & power, binding="motor power")
        _set(out, over & ~power, binding="motor torque")
        _set(out, over, feasible=0.0, margin=x["avail"] - np.abs(x["T_m"]), margin_unit="N m")
        rest = rest & ~over
    margin = np.minimum(b["one_way"], slack)
    _set(out, rest, feasible=1.0, binding="none", margin=margin, margin_unit="N m")


#: regen_batch's causes of a braking downshift -> the map's binding (motor: torque or power
#: by the speed where it binds).
_REGEN_BINDING = {"one-way": "one-way element would carry negative torque",
                  "gear A speed": "motor speed", "transfer speed": "motor speed",
                  "speed": "motor speed", "premise": "premise",
                  "transfer drives": "on-coming element would have to drive",
                  "inertia drives": "on-coming element would have to drive",
                  "hold drives": "on-coming element would have to drive",
                  "clutch rate": "clutch torque rate", "never": "never synchronises",
                  "sync time": "sync time", "not decided": "not decided", "": "none"}
_REGEN_MOTOR = {"gear A torque": "A", "transfer torque": "A", "hold torque": "max",
                "gear B torque": "B"}


def _regen_downshift(out, motor: Motor, m: np.ndarray, b: dict) -> None:
    cause = b["cause"]
    _set(out, m, feasible=np.where(b["no_verdict"], np.nan, b["feasible"].astype(float)),
         margin=b["margin"], margin_unit=b["margin_unit"], sync_time_s=b["t_s"])
    for name, binding in _REGEN_BINDING.items():
        _set(out, m & (cause == name), binding=binding)
    for name, gear in _REGEN_MOTOR.items():
        w = motor.w_max if gear == "max" else b[gear]["w"]
        power = np.asarray(motor.T_avail(w) < motor.T_max)  # past the corner: P_max binds
        where = m & (cause == name)
        _set(out, where & power, binding="motor power")
        _set(out, where & ~power, binding="motor torque")


def _theorem1(out, sh, sc, veh, motor, m, t_tr, _max_sync, _figures,
              inertia: bool = True) -> None:
    """The Theorem 1 cells: :func:`.theorem1.theorem1_batch` (``applies``: check's premises),
    then check's inertia phase after the torque phase (:func:`.theorem1.theorem1_inertia`;
    without ``inertia``, none: gear B at t_tr)."""
    b = theorem1_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, t_tr)
    if not b["applies"]:  # check's no verdict (orientation or sign condition)
        _set(out, m, binding="premise")
        return
    over = b["w_in"] > motor.w_max
    _set(out, m, required_power_W=b["P_m"], power_limit_W=b["P_limit"],
         feasible=b["feasible"].astype(float))
    avail = motor.T_avail(b["w_in"])
    power = b["P_limit"] < motor.T_max * b["w_in"] - 1e-9  # past the corner: P_max binds
    _set(out, m & over, binding="motor speed", margin=motor.w_max - b["w_in"],
         margin_unit="rad/s")
    rest = m & ~over
    _set(out, rest & power, margin=b["P_limit"] - b["P_m"], margin_unit="W")
    _set(out, rest & ~power, margin=avail - b["T_m"], margin_unit="N m")
    bad = rest & ~b["feasible"]
    _set(out, bad & power, binding="motor power")
    _set(out, bad & ~power, binding="motor torque")
    # check's rate-limited inertia phase after the torque phase (theorem1.theorem1_inertia)
    at = np.flatnonzero(m & b["feasible"] & (sh.consts["r_A"] * sc.w_out0 <= motor.w_max))
    if not inertia:
        out["inertia_duration_s"][at] = 0.0
    elif len(at):
        T_m = np.broadcast_to(b["T_m"], m.shape)[at]
        d = theorem1_inertia(sh, motor, veh.dTdt_max, sc.w_out0[at], sc.a_out[at], sc.T_o[at],
                             t_tr, T_m)
        out["inertia_duration_s"][at] = d
        none = at[~np.isfinite(d)]
        out["feasible"][none] = np.nan
        out["binding"][none] = "premise"


def _theorem2(out, sh, sc, veh, motor, m, t_tr, _max_sync, figures,
              profile: str = "rate-limited") -> None:
    """The Theorem 2 cells, in :func:`.theorem2.theorem2`'s order: the off-going element
    that would have to drive, then the shift's sign conditions, then the batched search."""
    drive = m & (sc.T_A0 * sh.consts["k_A"] <= 0)
    _set(out, drive, binding="off-going element would have to drive")
    if failed_conditions(conditions(sh), theorem2.PREMISES):
        _set(out, m & ~drive, binding="premise")
        return
    # Where the motor is over its speed limit before the shift, check's verdict is decided
    # there (_pre_shift): no speed phase is integrated and its figures stay nan.
    m = m & ~drive & ~(sh.consts["r_A"] * sc.w_out0 > motor.w_max)
    idx = np.flatnonzero(m)
    if not len(idx):
        return
    b = theorem2_batch.Batch(sh, motor, veh.dTdt_max, sc.w_out0, sc.a_out, sc.T_o, sc.T_m0)
    # Refined always: the transfer's start decides gear B's check at the end of the shift.
    r = theorem2_batch.search(b, idx, t_tr, refine=True, profile=profile)
    ok = np.isfinite(r["delta_m_required"])
    # The transfer used (check's): from the smallest sufficient Delta_M, at t1 and w1.
    t1, w1 = np.full(len(idx), np.nan), np.full(len(idx), np.nan)
    t1[ok], w1[ok] = 0.0, sh.consts["r_A"] * sc.w_out0[idx[ok]]
    go = np.flatnonzero(ok & (r["delta_m_required"] > 0))
    if len(go):
        t1[go] = theorem2_batch.speed_phase(b, idx[go], r["delta_m_required"][go, None])[3][:, 0]
        w1[go] = r["delta_m_required"][go] + b.r_A * b.w_out(idx[go], t1[go])
    duration = np.full(len(idx), t_tr)
    used = np.flatnonzero(ok)
    if len(used):  # check's rate-limited inertia phase after the transfer (theorem2._inertia)
        at = idx[used]
        t_end, _, M0 = theorem2_batch.transfer_end(b, at, t1[used], w1[used], t_tr, profile)
        if profile != "linear":
            duration[used] = t_end - t1[used]
        out["inertia_duration_s"][at] = inertia_after(b, at, sc.T_o[at], t_end, M0)
    out["transfer_start_s"][idx] = t1
    out["transfer_duration_s"][idx] = np.where(ok, duration, np.nan)
    out["feasible"][idx] = ok.astype(float)
    out["delta_m_max_rad_s"][idx] = r["delta_m_max"]
    out["delta_m_required_rad_s"][idx] = r["delta_m_required"]
    out["delta_s_rad_s"][idx] = r["delta_s"]
    out["margin"][idx] = np.where(ok, r["delta_m_max"] - r["delta_m_required"], r["best_low"])
    out["margin_unit"][idx] = "rad/s"
    # Infeasible: a Delta_M that never grows is the motor's fault (torque or power at the
    # start); otherwise every transfer ends reversed.
    w0 = sh.consts["r_A"] * sc.w_out0[idx]
    power = motor.P_max < motor.T_max * w0
    binding = np.where(r["delta_m_max"] <= 0,
                       np.where(power, "motor power", "motor torque"),
                       np.where(r["speed_phase_end"] == 0, "motor speed",
                                "delta_s < 0 after the transfer"))
    # check's order: a transfer that cannot end inside the window is named first
    late = r["transfer_duration"] > t_tr * (1 + 1e-12)
    binding = np.where(late, "torque-rate limit", binding)
    out["binding"][idx] = np.where(ok, "none", binding)
    out["margin"][idx] = np.where(~ok & late, t_tr - r["transfer_duration"],
                                  out["margin"][idx])
    out["margin_unit"][idx] = np.where(~ok & late, "s", "rad/s")
    if profile != "linear" and not theorem2.best_is_proved(sh):  # check's no verdict
        unproved = idx[~ok & ~late]
        out["feasible"][unproved] = np.nan
        out["binding"][unproved] = "premise"
    no_inertia = idx[ok & ~np.isfinite(out["inertia_duration_s"][idx])]
    out["feasible"][no_inertia] = np.nan
    out["binding"][no_inertia] = "premise"
    if idle_one_way(sh):  # check's speed-phase lock (check._speed_phase_lock)
        feas = idx[out["feasible"][idx] == 1.0]
        w_out1 = sc.w_out0[feas] + sc.a_out[feas] * out["transfer_start_s"][feas]
        w_in1 = sh.consts["r_A"] * w_out1 + out["delta_m_required_rad_s"][feas]
        lock = first_lock(locks_above_gear_A(sh, w_out1, w_in1), feas.shape)[0]
        out["feasible"][feas[lock]] = 0.0
        out["binding"][feas[lock]] = "one-way element locks in the speed phase"


def _theorem3(out, sh, sc, veh, motor, m, _t_tr, max_sync, _figures) -> None:
    """The Theorem 3 cells, decided by :func:`.theorem3.theorem3_batch` (closed form where
    admissible, the held-torque law elsewhere: ``check``'s one logic)."""
    if failed_conditions(conditions(sh), PREMISES):  # theorem3_batch's ``applies``
        _set(out, m, binding="premise")
        return
    b = theorem3_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, max_sync)
    t_s, w_peak = b["t_s"], b["w_peak"]
    drives = m & b["drives"]  # the premise the motor torque cannot restore
    _set(out, drives, binding="off-going element would have to drive")
    m = m & ~drives
    undecided = m & b["undecided"]  # the integration's step budget spent: no verdict
    _set(out, undecided, binding="not decided")
    m = m & ~undecided
    _set(out, m, sync_time_s=t_s)
    # an early on-coming torque may be faster than the law (HELD_PREMISE) and the vertex law
    # does not apply: no "infeasible"
    slow = np.zeros_like(m) if max_sync is None else t_s > max_sync
    unproved = m & b["faster_possible"] & (~np.isfinite(t_s) | (w_peak > motor.w_max) | slow)
    _set(out, unproved, binding="premise")
    m = m & ~unproved
    never = m & ~np.isfinite(t_s)
    _set(out, never, feasible=0.0, binding="never synchronises")
    m = m & ~never
    over = m & (w_peak > motor.w_max)
    _set(out, over, feasible=0.0, binding="motor speed", margin=motor.w_max - w_peak,
         margin_unit="rad/s")
    m = m & b["feasible"]
    if max_sync is not None:
        slow = m & (t_s > max_sync)
        _set(out, slow, feasible=0.0, binding="sync time", margin=max_sync - t_s,
             margin_unit="s")
        m = m & ~slow
    _set(out, m, feasible=1.0, binding="none", margin=motor.w_max - w_peak,
         margin_unit="rad/s")


def _gear_B(out, sh: Shift, sc: Scenario, motor: Motor, m: np.ndarray, which: str,
            t_tr: float) -> None:
    """check's gear-B test (:func:`.check.shift_end`, :mod:`.gear_b`): feasible cells at the
    end of their construction, cells without a verdict where gear B never carries."""
    end = {"1": t_tr + out["inertia_duration_s"],
           "2": out["transfer_start_s"] + out["transfer_duration_s"] + out["inertia_duration_s"],
           "3": out["sync_time_s"] + t_tr}[which]
    feas = m & (out["feasible"] == 1.0) & np.isfinite(end)
    _set(out, feas, shift_end_s=end)
    g = gear_B_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, np.where(feas, end, 0.0))
    none = m & np.isnan(out["feasible"])
    bad = feas & ~g["carries"] | none & never_carries(sh, motor, sc.w_out0, sc.a_out, sc.T_o)
    _set(out, bad, feasible=0.0, binding="gear B cannot carry the demand", margin=g["margin"],
         margin_unit=g["margin_unit"])


def _pre_shift(out, sh: Shift, sc: Scenario, motor: Motor) -> None:
    """check's overrides: a gear whose other one-way element would lock, the motor already
    over speed in gear A, or a demand over 100 %."""
    w0 = sh.consts["r_A"] * sc.w_out0
    locks = one_way_locks(sh, sc.w_out0, sc.a_out)
    locks = np.broadcast_to(locks["A"] | locks["B"], np.shape(w0))
    idle = ~locks & first_lock(idle_locks(sh, sc.w_out0, sc.a_out), np.shape(w0))[0]
    over = ~locks & ~idle & (w0 > motor.w_max)
    demand = ~locks & ~idle & ~over & (np.abs(sc.dtd) > 1 + 1e-9)  # braking as driving
    _set(out, locks, feasible=0.0, binding="one-way element locks in a gear", margin=np.nan,
         margin_unit="")
    _set(out, idle, feasible=0.0, binding=IDLE_LOCKS, margin=np.nan, margin_unit="")
    _set(out, over, feasible=0.0, binding="motor speed", margin=motor.w_max - w0,
         margin_unit="rad/s")
    _set(out, demand, feasible=0.0, binding="demand over 100 %",
         margin=100 * (1 - np.abs(sc.dtd)), margin_unit="%")


#: The text fields of a grid, held as small integer codes into these names.
CODES = {"theorem": ("", "1", "2", "3", "regen"), "binding": tuple(BINDINGS),
         "margin_unit": ("", "W", "N m", "rad/s", "s", "%", "N m/s")}


def encode(field: str, names: np.ndarray) -> np.ndarray:
    codes = np.zeros(names.shape, dtype=np.int8)
    for k, name in enumerate(CODES[field]):
        codes[names == name] = k
    return codes


def decode(field: str, codes: np.ndarray) -> np.ndarray:
    """The names of a coded field (``theorem``, ``binding``, ``margin_unit``)."""
    return np.array(CODES[field])[codes]


def grid_verdicts(sh: Shift, veh: Vehicle, motor: Motor, speed_kmh: np.ndarray,
                  values: np.ndarray, axis: str, t_tr: float = 0.2,
                  max_sync_time: float | None = None,
                  progress: Callable[[int, int], None] | None = None,
                  figures: bool = True, transfer_profile: str = "rate-limited") -> dict:
    """Verdicts on the grid speed_kmh x values (``axis`` ``accel_mps2`` or ``dtd_percent``),
    in chunks of :data:`CHUNK` points; every field an array of shape (speeds, values), the
    text fields as int8 codes (:func:`decode`)."""
    shape = (len(speed_kmh), len(values))
    n = shape[0] * shape[1]
    out = {"feasible": np.full(n, np.nan), **{k: np.zeros(n, np.int8) for k in CODES},
           **{k: np.full(n, np.nan) for k in FIGURES}}
    sp = np.repeat(np.asarray(speed_kmh, float), shape[1])
    vs = np.tile(np.asarray(values, float), shape[0])
    chunk = max(1024, min(CHUNK, -(-n // 4)))  # at least four steps of the progress bar
    for lo in range(0, n, chunk):
        hi = min(lo + chunk, n)
        kw = ({"accel": vs[lo:hi]} if axis == "accel_mps2"
              else {"dtd": vs[lo:hi] * PERCENT})
        c = verdicts(sh, veh, motor, sp[lo:hi] * KMH, t_tr=t_tr, max_sync_time=max_sync_time,
                     figures=figures, transfer_profile=transfer_profile, **kw)
        out["feasible"][lo:hi] = c.feasible
        out["theorem"][lo:hi] = encode("theorem", c.theorem)
        out["binding"][lo:hi] = encode("binding", c.binding)
        out["margin_unit"][lo:hi] = encode("margin_unit", c.margin_unit)
        for k in FIGURES:
            out[k][lo:hi] = c.figures[k]
        if progress is not None:
            progress(hi, n)
    return {k: v.reshape(shape) for k, v in out.items()}


def boundary_search(sh: Shift, veh: Vehicle, motor: Motor, speed_kmh: np.ndarray,
                    values: np.ndarray, axis: str, feasible: np.ndarray, t_tr: float = 0.2,
                    max_sync_time: float | None = None, tol: float = 1e-4,
                    transfer_profile: str = "rate-limited") -> dict:
    """The feasibility boundary per speed (for a TCU) on the grid's range: the largest and
    the smallest value of the axis (acceleration m/s^2 or demand %) where the verdict is
    feasible, searched between the roots of the verdict's affine criteria as the C boundary
    searches (:func:`.boundary.boundary`), so a feasible band narrower than the grid step is
    found.

    Returns arrays by speed: ``accel_max_mps2``, ``dtd_max_percent`` (the demand at that
    point), ``accel_min_mps2``, ``dtd_min_percent`` (nan where nothing is feasible) and
    ``max_at_range_end``, ``min_at_range_end`` (the limit lies beyond the range).
    """
    from .boundary import boundary

    return boundary(sh, veh, motor, speed_kmh, values, axis, feasible, t_tr, max_sync_time,
                    tol, transfer_profile)
