"""Which theorem decides a shift in a scenario, and the verdict: the one dispatch that
``gearsym check``, ``trajectory`` and the figures share."""

from __future__ import annotations

import numpy as np

from ..units import KMH
from .gear_b import gear_B_batch, never_carries, one_way_locks
from .one_way_idle import idle_locks, locks_above_gear_A, turning
from .regen import regen
from .theorem1 import theorem1
from .theorem2 import theorem2
from .theorem3 import theorem3
from .types import DEFAULT_DTDT_MAX, DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift, Verdict


def braking(sh: Shift, T_m0, T_A0):
    """Whether the shift is a braking one (scenario 3, ``"regen"``), for scalars or arrays:
    decided by the element torques, not the sign of the motor torque. The power-on
    strategies (Theorems 1-3) hand the output over through the off-going element while it
    carries torque in the direction its slip gives it with the input above gear-A speed (a
    downshift's inertia phase, Theorem 2's speed phase; a one-way element's locking
    direction): sign(k_A) T_A0 > 0 in gear A. Where it carries none or the opposite (light
    demand, coasting: the output feeds the input) only the braking strategy hands the output
    over; the motor torque's own sign at 0 % flips with rounding, the element's does not."""
    return np.sign(sh.consts["k_A"]) * np.asarray(T_A0) <= 0


def theorem_for(sh: Shift, sc: Scenario) -> str:
    """The theorem that decides ``sh`` in ``sc``: ``"regen"`` for a braking shift
    (:func:`braking`: the off-going element does not transmit torque in its driving
    direction), else 1 (upshift off a one-way element), 2 (upshift off a friction element)
    or 3 (downshift)."""
    return "regen" if braking(sh, sc.T_m0, sc.T_A0) else driving_theorem(sh)


def driving_theorem(sh: Shift) -> str:
    """The theorem that decides ``sh`` where it is not a braking shift: 1 (upshift off a
    one-way element), 2 (upshift off a friction element) or 3 (downshift)."""
    if sh.upshift:
        return "1" if sh.off_one_way else "2"
    return "3"


def check(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
          dTdt_max: float = DEFAULT_DTDT_MAX, max_sync_time: float | None = None,
          transfer_profile: str = "rate-limited") -> Verdict:
    """Pick the theorem that decides this shift in this scenario, and apply it.
    ``transfer_profile``: Theorem 2's torque transfer, the best admissible one inside t_tr
    (``"rate-limited"``) or the paper's linear ramp over t_tr (``"linear"``)."""
    which = theorem_for(sh, sc)
    if which == "regen":
        v = regen(sh, sc, motor, t_tr, dTdt_max, max_sync_time)
    elif which == "1":
        v = theorem1(sh, sc, motor, t_tr, dTdt_max)
    elif which == "2":
        v = theorem2(sh, sc, motor, t_tr, dTdt_max, transfer_profile)
    else:
        v = theorem3(sh, sc, motor, max_sync_time)
    if bool(input_backwards(sh, sc.w_out0, sc.a_out)):
        _backwards(v, sh)
    elif which != "regen":
        needs = friction_needed(sh, which)
        if needs is not None:
            _no_friction(v, sh, needs)
    if which == "2" and v.feasible:
        _speed_phase_lock(v, sh, sc)
    if which != "regen":  # the braking shift checks both gears itself
        _gear_B(v, sh, sc, motor, shift_end(which, v.values, t_tr))
    w_in0 = sh.consts["r_A"] * sc.w_out0
    v.values = {**v.values, "scenario": {
        "speed_kmh": sc.v0 / KMH, "accel_mps2": sc.a, "dtd_percent": 100 * sc.dtd,
        "wheel_load_Nm": sc.T_o, "road_load_Nm": sc.T_v, "motor_speed_rad_s": w_in0,
        "motor_torque_Nm": sc.T_m0, "motor_torque_available_Nm": motor.T_avail(w_in0)}}
    if v.feasible:  # the witness, built only when asked for (map never is)
        v.witness_builder = _witness_builder(sh, sc, motor, t_tr, dTdt_max, transfer_profile,
                                             max_sync_time)
    reached = "the braking shift (scenario 3)" if which == "regen" else f"Theorem {which}"
    locks = {g: bool(x) for g, x in one_way_locks(sh, sc.w_out0, sc.a_out).items()}
    idle = next((e for e, x in idle_locks(sh, sc.w_out0, sc.a_out).items() if x), None)
    idle_in_A = idle is not None and sh.consts[f"one_way_A:{idle}"] * turning(
        sc.w_out0, sc.a_out) > 0
    if locks["A"] or locks["B"]:
        gear, other = sh.name.split(":") if locks["A"] else sh.name.split(":")[::-1]
        element = sh.on if locks["A"] else sh.off
        v.feasible = False
        v.values["blocked_by"] = "one-way element locks in a gear"
        v.reason = (f"in gear {gear} the one-way element {element} of gear {other} would slip "
                    "the way it cannot (it locks and carries instead), so gear "
                    f"{gear} cannot be held with the vehicle moving and {reached} is not "
                    "reached.")
    elif idle:
        v.feasible = False
        v.values.pop("one_way_locks_in_speed_phase", None)
        v.values["blocked_by"] = f"one-way element {idle} locks"
        v.reason = (f"the one-way element {idle}, engaged in neither gear, would slip the way "
                    f"it cannot at gear-{'A' if idle_in_A else 'B'} speed (it locks and "
                    f"carries instead), so shift {sh.name} cannot be made with the vehicle "
                    f"moving as it is and {reached} is not reached.")
    elif w_in0 > motor.w_max:
        v.feasible = False
        v.values["blocked_by"] = "motor speed limit"
        v.reason = (f"the motor would already exceed its speed limit in gear "
                    f"{sh.name.split(':')[0]} ({w_in0:.1f} > {motor.w_max:.1f} rad/s) before "
                    f"the shift starts, so {reached} is not reached.")
    elif abs(sc.dtd) > 1 + 1e-9:  # the limit binds braking as it binds driving
        v.feasible = False
        v.values["blocked_by"] = "torque demand over 100 %"
        v.reason = (f"the scenario needs {100 * abs(sc.dtd):.0f} % of the motor torque "
                    f"available ({sc.T_m0:.1f} N m against {motor.T_avail(w_in0):.1f} N m) "
                    f"{'to brake ' if sc.T_m0 < 0 else ''}before the shift starts, so "
                    f"{reached} is not reached.")
    return v


def _speed_phase_lock(v: Verdict, sh: Shift, sc: Scenario) -> None:
    """Theorem 2's speed phase raises the input Delta_M above gear-A speed: where a one-way
    element of neither gear would lock at the transfer's start (:mod:`.one_way_idle`), the
    construction is not the modelled one and the verdict is not feasible. Checked where the
    input is highest above gear-A speed, the start of the transfer from the smallest
    sufficient Delta_M (a larger one, reached later, lifts w_in / w_out further while Delta_M
    grows faster than r_A w_out)."""
    t1, dm = v.values.get("transfer_start_s"), v.values.get("delta_m_required_rad_s")
    if t1 is None or dm is None:
        return
    w_out1 = sc.w_out0 + sc.a_out * t1
    w_in1 = sh.consts["r_A"] * w_out1 + dm
    idle = next((e for e, x in locks_above_gear_A(sh, w_out1, w_in1).items() if x), None)
    if idle is None:
        return
    v.feasible = False
    v.values["one_way_locks_in_speed_phase"] = idle
    v.reason = (f"the speed phase raises the motor {dm:.1f} rad/s above gear-A speed, where "
                f"the one-way element {idle}, engaged in neither gear, would slip the way it "
                "cannot (it locks and carries instead): Theorem 2's construction is not "
                "possible.")


#: The element each power-on construction controls while it slips, by theorem: Theorems 1
#: and 2 hand the torque to the on-coming element at gear-A speed, Theorem 3 holds the
#: output through the off-going one in the inertia phase (Eq:T1).
SLIPPING_CARRIER = {"1": "on-coming", "2": "on-coming", "3": "off-going"}


def friction_needed(sh: Shift, which: str) -> str | None:
    """``"on-coming"`` or ``"off-going"`` where the element that theorem ``which``'s
    construction makes carry torque while it slips is a one-way one, which carries none
    while it slips (Eq:torqueOWC); None where the premise holds (or for the braking shift,
    whose own checks cover its one-way elements)."""
    role = SLIPPING_CARRIER.get(which)
    one_way = {"on-coming": sh.on_one_way, "off-going": sh.off_one_way}.get(role, False)
    return role if one_way else None


def _no_friction(v: Verdict, sh: Shift, role: str) -> None:
    element = sh.on if role == "on-coming" else sh.off
    v.feasible = None
    v.values["premise_failed"] = f"{role.replace('-', '_')}_friction"
    v.reason = (f"no verdict: Theorem {v.theorem}'s construction makes the {role} element "
                f"carry torque while it slips, and {element} is a one-way element, which "
                "carries none until it locks (Eq:torqueOWC); the theorem does not decide this "
                "shift.")


def input_backwards(sh: Shift, w_out0, a_out) -> np.ndarray:
    """Where the input turns backwards in gear A (a reverse gear with the vehicle moving
    forward): the constructions take a forward-turning input (the speed phase above gear-A
    speed, the inertia phase at +T_max, the braking order by ``sign(k_A) T_A0``), and with
    the input mirrored they build the other shift (random topology 11's R2:R1: Theorem 3's
    "never synchronises" where the oracle finds a shift). The output's direction is
    :func:`.one_way_idle.turning`'s."""
    return sh.consts["r_A"] * turning(w_out0, a_out) < 0


def _backwards(v: Verdict, sh: Shift) -> None:
    v.feasible = None
    v.values["premise_failed"] = "input_turns_forward"
    v.reason = (f"no verdict: in gear {sh.name.split(':')[0]} the motor turns backwards with "
                "the vehicle moving forward, and the theorems' constructions take it to turn "
                "forward; the theorem does not decide this shift.")


def _witness_builder(sh: Shift, sc: Scenario, motor: Motor, t_tr: float, dTdt_max: float,
                     transfer_profile: str, max_sync_time: float | None = None):
    def build() -> dict:
        from .certify import witness

        return witness(sh, sc, motor, t_tr, dTdt_max, transfer_profile, max_sync_time)
    return build


def shift_end(which: str, values: dict, t_tr: float) -> float | None:
    """When the theorem's construction ends in gear B (s), None where it has none: Theorem 1
    after the torque phase (t_tr) and the rate-limited inertia phase after it, Theorem 2
    after the transfer used from the smallest sufficient Delta_M and the rate-limited inertia
    phase after it (:mod:`.inertia_b`), Theorem 3 after the torque phase that follows
    synchronisation."""
    if which in ("1", "2"):  # the torque phase or transfer used, and the inertia phase
        t1 = values.get("transfer_start_s", 0.0 if which == "1" else None)
        if t1 is None or values.get("inertia_duration_s") is None:
            return None
        return t1 + values.get("transfer_duration_s", t_tr) + values["inertia_duration_s"]
    t_s = values.get("sync_time_s")
    return None if t_s is None else t_s + t_tr


def _gear_B(v: Verdict, sh: Shift, sc: Scenario, motor: Motor, t_end: float | None) -> None:
    """Gear B carries the demand (:mod:`.gear_b`): at the construction's end where the theorem
    found the shift feasible; for a cell without a verdict, where it cannot at any end."""
    b_name = sh.name.split(":")[1]
    if v.feasible and t_end is not None:
        g = gear_B_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, t_end)
        when = f"at the end of the shift ({t_end:.3f} s)"
    elif v.feasible is None and bool(never_carries(sh, motor, sc.w_out0, sc.a_out, sc.T_o)):
        g = gear_B_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, 0.0)
        when = "at any end of the shift (the need only grows as the output speeds up)"
    else:
        return
    w, T_m, avail = float(g["w"]), float(g["T_m"]), float(g["avail"])
    v.values["gear_B"] = {"gear": b_name, "shift_end_s": t_end, "motor_speed_rad_s": w,
                          "motor_torque_required_Nm": T_m, "motor_torque_available_Nm": avail,
                          "motor_power_required_W": abs(T_m) * w,
                          "motor_power_available_W": avail * w}
    if bool(g["over_speed"]):
        v.feasible = False
        v.reason = (f"gear {b_name} cannot carry the demand: the motor would exceed its speed "
                    f"limit in gear {b_name} {when} ({w:.1f} > {motor.w_max:.1f} rad/s), so "
                    f"the shift cannot end without jerk.")
    elif bool(g["over_torque"]):
        what = "power" if avail < motor.T_max else "torque"
        v.feasible = False
        v.reason = (f"gear {b_name} cannot carry the demand: {when} the motor would need "
                    f"{T_m:.1f} N m in gear {b_name} at {w:.1f} rad/s, beyond the "
                    f"{avail:.1f} N m its {what} limit allows, so the shift cannot end "
                    "without jerk.")


# What each figure of a verdict is, for people: key -> (label, unit, scale from SI).
LABELS: dict[str, tuple[str, str, float]] = {
    "required_power_W": ("motor power the torque phase needs at its end", "kW", 1e-3),
    "power_limit_W": ("motor power limit", "kW", 1e-3),
    "required_torque_Nm": ("motor torque needed then", "N m", 1.0),
    "motor_speed_rad_s": ("motor speed then", "rad/s", 1.0),
    "delta_m_max_rad_s": ("largest reachable Delta_M (motor speed above the gear-{a} speed, "
                          "end of the speed phase)", "rad/s", 1.0),
    "delta_m_required_rad_s": ("smallest Delta_M that keeps Delta_S >= 0", "rad/s", 1.0),
    "delta_s_rad_s": ("Delta_S (motor speed above the gear-{a} speed) after the torque transfer "
                      "started from the largest Delta_M, {delta_m_max_rad_s:.1f} rad/s",
                      "rad/s", 1.0),
    "speed_phase_s": ("duration of the speed phase up to the largest Delta_M", "s", 1.0),
    "speed_phase_end": ("what ends the speed phase", "", 1.0),
    "transfer_start_s": ("start of the torque transfer from the smallest sufficient Delta_M",
                         "s", 1.0),
    "motor_ramp_rate_Nm_s": ("motor torque ramp-rate limit", "N m/s", 1.0),
    "transfer_time_s": ("torque-transfer window t_tr", "s", 1.0),
    "transfer_profile": ("torque-transfer shape", "", 1.0),
    "transfer_duration_s": ("duration of the transfer used (the off-going torque falling at "
                            "the rate limit)", "s", 1.0),
    "inertia_duration_s": ("duration of the inertia phase after it (the on-coming torque "
                           "within dTdt_max)", "s", 1.0),
    "sync_time_s": ("time until the motor synchronises with gear {b}", "s", 1.0),
    "sync_speed_rad_s": ("motor speed at synchronisation (gear {b})", "rad/s", 1.0),
    "sync_time_closed_form_s": ("synchronisation time by the paper's closed form "
                                "(Eq:thm3adapt)", "s", 1.0),
    "sync_time_brentq_s": ("synchronisation time by root finding", "s", 1.0),
    "motor_torque_limited_to_Nm": ("motor torque held below", "N m", 1.0),
    "inertia_phase": ("inertia phase", "", 1.0),
    "peak_motor_speed_rad_s": ("highest motor speed of the inertia phase", "rad/s", 1.0),
    "premise_failed": ("premise that fails", "", 1.0),
    "not_decided_after_steps": ("integration steps spent without a verdict", "", 1.0),
    "off_going_torque_Nm": ("off-going element torque at the start", "N m", 1.0),
    "on_coming_torque_Nm": ("on-coming element torque at the end", "N m", 1.0),
    "motor_torque_Nm": ("motor torque at the start", "N m", 1.0),
    # the braking downshift's construction (numeric/regen.py)
    "strategy": ("order of the phases", "", 1.0),
    "motor_torque_transfer_end_Nm": ("motor torque at the end of the torque phase (gear-{a} "
                                     "speed)", "N m", 1.0),
    "on_coming_torque_transfer_end_Nm": ("on-coming element torque at the end of the torque "
                                         "phase", "N m", 1.0),
    "clutch_torque_rate_Nm_s": ("clutch torque rate of the torque phase", "N m/s", 1.0),
    "speed_limit_reached_s": ("time the motor reaches its speed limit and waits there",
                              "s", 1.0),
    "motor_waits_at_rad_s": ("motor speed it waits at for gear {b} to come within its limits",
                             "rad/s", 1.0),
}
_NONE = {"delta_m_required_rad_s": "none (no Delta_M keeps Delta_S >= 0)",
         "transfer_start_s": "none (no Delta_M keeps Delta_S >= 0)",
         "sync_time_s": "never (the motor does not synchronise)",
         "motor_ramp_rate_Nm_s": "unlimited"}
_SUFFIXES = (("_Nm_s", "N m/s"), ("_rad_s", "rad/s"), ("_Nm", "N m"), ("_W", "W"),
             ("_s", "s"))


def value_lines(v: Verdict) -> list[str]:
    """Each figure of a verdict as ``label: value unit`` (the text of ``gearsym check``);
    none of the theorem's figures when the scenario is blocked before the theorem applies."""
    if "blocked_by" in v.values:
        return [f"blocked by: {v.values['blocked_by']} (before the shift; the theorem's "
                "figures do not apply)"]
    a, _, b = v.shift.partition(":")
    fields = {k: x for k, x in v.values.items() if isinstance(x, (int, float))}
    fields.setdefault("delta_m_max_rad_s", float("nan"))
    out = []
    for key, value in v.values.items():
        if key in ("scenario", "witness", "certified", "certification"):
            continue  # the witness and its replay have lines of their own (certify.py)
        if key == "motor_limits":  # regen: required and available, gear by gear
            out.extend(_limit_lines(value))
            continue
        if key == "gear_B":  # the motor in gear B at the end of the shift
            out.extend(_limit_lines([value]))
            continue
        label, unit, scale = LABELS.get(key, (None, "", 1.0))
        if label is None:
            label = key.replace("_", " ")
            for suffix, u in _SUFFIXES:
                if key.endswith(suffix):
                    label, unit = key[: -len(suffix)].replace("_", " "), u
                    break
        label = label.format(a=a, b=b, **fields)
        if value is None or (isinstance(value, float) and value == float("inf")
                             and key in _NONE):
            shown = _NONE.get(key, "none")
        elif isinstance(value, float):
            shown = f"{value * scale:.4g} {unit}".rstrip()
        else:
            shown = f"{value} {unit}".rstrip()
        out.append(f"{label}: {shown}")
    return out


_LIMIT_FIGURES = (("motor_speed_rad_s", "motor speed", "rad/s", 1.0),
                  ("motor_torque_required_Nm", "motor torque required", "N m", 1.0),
                  ("motor_torque_available_Nm", "motor torque available", "N m", 1.0),
                  ("motor_power_required_W", "motor power required", "kW", 1e-3),
                  ("motor_power_available_W", "motor power available", "kW", 1e-3))


def _limit_lines(limits: list[dict]) -> list[str]:
    return [f"{label} in gear {entry['gear']}: {entry[key] * scale:.4g} {unit}"
            for entry in limits for key, label, unit, scale in _LIMIT_FIGURES]
