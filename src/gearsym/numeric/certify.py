"""Certified verdicts (issue 16, item 1): the witness of a feasible verdict, and its replay by
the forward hybrid simulation.

The **witness** is the actuation that the deciding theorem's proof constructs
(:func:`gearsym.numeric.trajectory.for_setup`: Theorem 1's torque phase then inertia phase,
Theorem 2's speed phase, the transfer actually chosen and the inertia phase, Theorem 3's
inertia phase then torque phase, the braking shift's torque then inertia phase), from the
scenario's state (``t = 0``) to a short hold in gear B, compacted to a few hundred samples:
the phases (start, end, each element's mode) and, at every sample, the motor torque and
speed, both element torques and slips and the output speed. A phase boundary appears twice
(the end of one phase, the start of the next), where the motor torque may step (an
element's torque is continuous in every construction).

The **replay** (:func:`certify`) drives :mod:`gearsym.numeric.simulate` (stick/slip, one-way
elements, events) open loop with the witness's commands (:func:`gearsym.numeric.forward.run`:
the motor torque, each slipping element's torque as its capacity, a stuck element's planned
reaction with the holding margin of :data:`gearsym.numeric.forward.HOLD_MARGIN`) from the
scenario's no-jerk state in gear A, and measures what the vehicle does: the output torque
against Definition 1's (Eq:tpoutt) constant ``T_o``, the vehicle acceleration and jerk, and
the use of every limit. :data:`TOLERANCES` and docs/certify.md say what passes and why.
"""

from __future__ import annotations

import heapq

import numpy as np

from . import forward, simulate
from .setup import Setup
from .trajectory import PRE, Trajectory, for_setup
from .types import DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift

#: Samples of a witness at most (the compact JSON); each phase gets at least MIN_PER_PHASE.
MAX_SAMPLES = 300
MIN_PER_PHASE = 6
#: The share of the samples placed evenly over the shift; the rest go where the linear
#: interpolation between them is worst (:func:`_select`), until within SAMPLE_TOL of the
#: torque (or speed) scale
SEED_SHARE = 2 / 3
SAMPLE_TOL = 1e-6
#: A phase's extrapolated start motor torque within this share of T_avail of the previous
#: phase's end is that end (the extrapolation's error, not a step of the construction)
CONTINUOUS = 1e-5
#: Relative slip below which an element counts as stuck in a phase (trajectory's own test).
STUCK_TOL = 1e-6
#: s over which a just-locked element's capacity rises to the holding margin in the replay.
HOLD_RAMP = 0.05
#: s, the window of the felt jerk (:func:`windowed_jerk`)
JERK_WINDOW = 0.01
#: What a replay must meet to certify the verdict (docs/certify.md justifies each).
TOLERANCES = {
    #: |T_s - T_o| at the wheel, relative to max(|T_o|, 5 % of the gear-A wheel torque at
    # T_max): the output torque of Definition 1
    "output_torque_rel": 0.02,
    # |a - a_target|, m/s^2 (the replay holds the road load at its start value)
    "accel_mps2": 0.02,
    # largest vehicle jerk felt over JERK_WINDOW, m/s^3
    "jerk_mps3": 0.5,
    # motor torque, power and speed, as fractions of their maxima (the command, not the
    # clipped torque; its power at the planned speed); element torque rate against dTdt_max
    "limit_use": 1.0 + 1e-4,
    # element torque against its slip, relative to the torque scale
    "direction_rel": 1e-6,
}


# ------------------------------------------------------------------ the witness
def _phase_modes(tr: Trajectory, idx: np.ndarray) -> dict[str, str]:
    """Each element's mode in a phase: stuck (no slip anywhere in it), open (slips and
    carries nothing) or slip (slips and carries torque)."""
    out = {}
    for e, r, T in (("A", tr.r_A, tr.T_A), ("B", tr.r_B, tr.T_B)):
        slip = tr.w_in[idx] - r * tr.w_out[idx]
        if np.all(np.abs(slip) <= STUCK_TOL * (1 + np.abs(tr.w_in[idx]))):
            out[e] = "stuck"
        elif np.all(np.abs(T[idx]) <= 1e-9 * (1 + np.max(np.abs(tr.T_m)))):
            out[e] = "open"
        else:
            out[e] = "slip"
    return out


def from_trajectory(sh: Shift, sc: Scenario, tr: Trajectory,
                    max_samples: int = MAX_SAMPLES) -> dict:
    """The witness (module docstring) of the trajectory ``tr`` of the scenario ``sc``: its
    gear-A lead-in dropped, time from the shift's start, each phase's start value
    extrapolated to the boundary (the trajectory samples a phase from one step after it),
    at most ``max_samples`` samples (:func:`_select`), each phase's end kept."""
    keep = tr.t >= PRE - 1e-12
    names = list(dict.fromkeys(tr.phase[keep]))
    total = float(tr.t[-1] - PRE)
    budget = max_samples - 2 * len(names)
    series = {"motor_torque_Nm": tr.T_m, "motor_speed_rad_s": tr.w_in, "T_A_Nm": tr.T_A,
              "T_B_Nm": tr.T_B}
    start = 0.0
    parts = []  # per phase: name, start, end, modes, times, values, the even picks
    for name in names:
        if name == "gear A":  # the lead-in: the scenario's state is its last sample
            continue
        idx = np.flatnonzero(keep & (tr.phase == name))
        end = float(tr.t[idx[-1]] - PRE)
        n = max(MIN_PER_PHASE, int(SEED_SHARE * budget * (end - start) / total)) \
            if total > 0 else 2
        pick = np.unique(np.round(np.linspace(0, len(idx) - 1, min(n, len(idx)))).astype(int))
        t = np.concatenate(([start], tr.t[idx] - PRE))
        vals = {}
        before = int(idx[0]) - 1  # the last sample of the phase before: the speed is continuous
        for key, y in series.items():
            y_ph = y[idx]
            if len(idx) >= 2 and tr.t[idx[0]] - PRE > start + 1e-12:  # extrapolate to start
                m = min(3, len(idx))  # through the first three samples (exact to O(DT^3))
                y0 = float(np.polyval(np.polyfit(tr.t[idx[:m]] - PRE - start, y_ph[:m],
                                                 m - 1), 0.0))
            else:
                y0 = y_ph[0]
            if before >= 0 and key != "motor_torque_Nm":
                # the speed is continuous, and so is each element's torque in the
                # construction (its 1 ms samples, which its own rate test reads: a step
                # there is a 1 ms rate in the witness too); only the motor torque may step.
                # Extrapolating a torque that kinks at the boundary (a rate-limited ramp
                # meeting a limit within three samples) would invent a step.
                y0 = y[before]
            elif before >= 0:
                # the motor torque, extrapolated along its limit (P_max / w), can overshoot
                # the limit by the extrapolation's error; the construction never does
                y0 = float(np.clip(y0, -tr.T_avail[before], tr.T_avail[before]))
                if abs(y0 - y[before]) <= CONTINUOUS * tr.T_avail[before]:
                    # no step but the extrapolation's error (a torque phase after an
                    # approach: 2.3e-4 N m, which freed a one-way brake just locked at zero
                    # reaction): continuous, as the construction is
                    y0 = float(y[before])
            vals[key] = np.concatenate(([y0], y_ph))
        pick = np.concatenate(([0], pick + 1))
        if tr.t[idx[0]] - PRE <= start + 1e-12:
            t = t[1:]
            vals = {k: v[1:] for k, v in vals.items()}
            pick = pick[1:] - 1
        parts.append((name, start, end, _phase_modes(tr, idx), t, vals, pick))
        start = end
    scale = {"motor_torque_Nm": tr.T_m, "T_A_Nm": tr.T_A, "T_B_Nm": tr.T_B}
    torque = max(float(np.max(np.abs(np.concatenate(list(scale.values()))))), 1.0)
    speed = max(float(np.max(np.abs(tr.w_in))), 1.0)
    chosen = _select([(t, vals) for _, _, _, _, t, vals, _ in parts],
                     [p[-1] for p in parts], max_samples,
                     {"motor_torque_Nm": torque, "T_A_Nm": torque, "T_B_Nm": torque,
                      "motor_speed_rad_s": speed})
    phases, rows = [], {k: [] for k in ("t_s", "motor_torque_Nm", "motor_speed_rad_s",
                                        "T_A_Nm", "T_B_Nm", "output_speed_rad_s",
                                        "slip_A_rad_s", "slip_B_rad_s", "phase")}
    for (name, start, end, modes, t, vals, _), sel in zip(parts, chosen):
        t = t[sel]
        vals = {k: v[sel] for k, v in vals.items()}
        w_out = sc.w_out0 + sc.a_out * t
        vals["output_speed_rad_s"] = w_out
        vals["slip_A_rad_s"] = sh.consts["k_A"] * (vals["motor_speed_rad_s"] - tr.r_A * w_out)
        vals["slip_B_rad_s"] = sh.consts["k_B"] * (vals["motor_speed_rad_s"] - tr.r_B * w_out)
        for key, v in vals.items():
            rows[key].extend(float(x) for x in v)
        rows["t_s"].extend(float(x) for x in t)
        rows["phase"].extend([name] * len(t))
        phases.append({"name": name, "start_s": start, "end_s": end, "modes": modes})
    power = np.abs(np.array(rows["motor_torque_Nm"]) * np.array(rows["motor_speed_rad_s"]))
    info = {k: v for k, v in tr.info.items() if isinstance(v, (int, float, str))}
    # where the construction itself breaks a limit or an element's law (the trajectory's own
    # test), from the shift's start on: a witness that does is no witness
    info["construction_saturated_s"] = float(np.sum(tr.saturated[keep]) * 1e-3)
    return {"source": "theorem", "construction": tr.info.get("strategy", ""),
            "elements": {"A": sh.off, "B": sh.on}, "phases": phases, "samples": rows,
            "construction_values": info,
            "peak_motor_power_W": float(power.max()),
            "peak_motor_speed_rad_s": float(np.max(np.abs(rows["motor_speed_rad_s"]))),
            "shift_end_s": phases[-1]["start_s"]}


def _select(parts: list[tuple[np.ndarray, dict]], seeds: list[np.ndarray], most: int,
            scale: dict[str, float]) -> list[np.ndarray]:
    """The samples of each phase the witness keeps: the ``seeds`` (evenly spaced, the first
    and the last of each phase), then, one at a time up to ``most`` in all, the sample where
    the linear interpolation between the kept ones is worst (the largest error of any series
    over its ``scale``), until it is within :data:`SAMPLE_TOL` everywhere. The replay
    interpolates the witness linearly: evenly spaced samples alone drop the kinks (the end
    of a motor's ramp, the start of an approach), and the replay's speed ran up to 0.24 rad/s
    off the plan across one."""
    def worst(k: int, i: int, j: int) -> tuple[float, int]:
        t, vals = parts[k]
        if j - i < 2:
            return 0.0, i
        x = (t[i + 1:j] - t[i]) / max(t[j] - t[i], 1e-300)
        err = np.zeros(j - i - 1)
        for key, y in vals.items():
            line = y[i] + x * (y[j] - y[i])
            err = np.maximum(err, np.abs(y[i + 1:j] - line) / scale[key])
        m = int(np.argmax(err))
        return float(err[m]), i + 1 + m

    chosen = [set(int(i) for i in s) | {len(p[0]) - 1} for p, s in zip(parts, seeds)]
    heap = []
    for k, sel in enumerate(chosen):
        order = sorted(sel)
        for i, j in zip(order[:-1], order[1:]):
            e, m = worst(k, i, j)
            if e > SAMPLE_TOL:
                heapq.heappush(heap, (-e, k, i, j, m))
    count = sum(len(c) for c in chosen)
    while heap and count < most:
        _, k, i, j, m = heapq.heappop(heap)
        chosen[k].add(m)
        count += 1
        for a, b in ((i, m), (m, j)):
            e, mm = worst(k, a, b)
            if e > SAMPLE_TOL:
                heapq.heappush(heap, (-e, k, a, b, mm))
    return [np.array(sorted(c), dtype=int) for c in chosen]


def witness(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
            dTdt_max: float = 20000.0, transfer_profile: str = "rate-limited",
            max_sync_time: float | None = None) -> dict:
    """The witness of a feasible verdict of :func:`gearsym.numeric.check.check` with the same
    arguments: the construction of the deciding theorem's proof, compacted."""
    tr = for_setup(sh, sc, motor, t_tr, dTdt_max, transfer_profile=transfer_profile,
                   max_sync_time=max_sync_time)
    return from_trajectory(sh, sc, tr)


def to_trajectory(sh: Shift, sc: Scenario, motor: Motor, w: dict,
                  offset: float = 0.0) -> Trajectory:
    """A witness as a :class:`~gearsym.numeric.trajectory.Trajectory`, for the replay (time
    from the shift's start) and for ``gearsym trajectory --witness`` (``offset`` =
    :data:`~gearsym.numeric.trajectory.PRE`: the time axis of the trajectories, which start
    in gear A that long before the shift)."""
    s = {k: np.array(v) for k, v in w["samples"].items()}
    speed = s["motor_speed_rad_s"]
    return Trajectory("witness", f"witness: {w.get('construction', '')}", sh.arch, sh.name,
                      s["t_s"] + offset, s["phase"], speed, s["output_speed_rad_s"],
                      s["motor_torque_Nm"], s["T_A_Nm"], s["T_B_Nm"],
                      motor.T_avail(np.abs(speed)), sc.T_o, sh.consts["r_A"], sh.consts["r_B"],
                      np.zeros(len(speed), bool),
                      {"strategy": w.get("construction", ""), "phases": w["phases"]})


def _stuck_masks(w: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, each element's hold fraction (:func:`gearsym.numeric.forward.commands`):
    0 where its phase lets it slip, 1 where it is meant to be stuck, ramped in over
    :data:`HOLD_RAMP` after a phase where it slipped (the element has just locked: a step of
    its capacity while the replay's slip is still a few microradians per second from zero
    would jolt the output for an instant)."""
    t = np.array(w["samples"]["t_s"])
    ph = w["samples"]["phase"]
    for p in w["phases"]:  # the oracle's witness names no modes: from its slips
        if "modes" not in p:
            sel = [i for i, q in enumerate(ph) if q == p["name"]]
            speed = np.abs(np.array(w["samples"]["motor_speed_rad_s"])[sel])
            p["modes"] = {e: "stuck" if np.all(np.abs(np.array(
                w["samples"][f"slip_{e}_rad_s"])[sel]) <= 1e-5 * (1 + speed)) else "slip"
                for e in "AB"}
    out = []
    for e in "AB":
        f = np.zeros(len(t))
        since = None  # start of the stuck run that follows a slip
        prev = None
        for p in w["phases"]:
            stuck = p["modes"][e] == "stuck"
            if stuck and prev is not None and prev != "stuck":
                since = p["start_s"]
            elif not stuck:
                since = None
            sel = np.array([q == p["name"] for q in ph])
            if stuck:
                f[sel] = 1.0 if since is None else np.clip((t[sel] - since) / HOLD_RAMP, 0, 1)
            prev = p["modes"][e]
        out.append(f)
    return out[0], out[1]


# ------------------------------------------------------------------ the replay
def replay(s: Setup, w: dict):
    """The forward hybrid simulation of the witness ``w`` from the scenario's state, the road
    load held at its start value (Definition 1's premise, docs/certify.md): the raw
    :class:`~gearsym.numeric.simulate.SimResult` (sampled every 1 ms and at every switch)."""
    tr = to_trajectory(s.shift, s.scenario, s.motor, w)
    res, _ = forward.run(s, tr, stuck=_stuck_masks(w), every_sample=True,
                         frozen_road_load=True)
    return res


def road_load_drift(s: Setup, v: np.ndarray) -> float:
    """m/s^2: how far the real road load (Eq:forces at the current speed) moves from its start
    value over the speeds ``v`` of a replay, over ``m r_w``: the error of Definition 1's
    premise over this shift, which the replay does not simulate."""
    c0, c1, c2 = simulate.road_quadratic(s.vehicle)
    T_v = c0 + (c1 + c2 * v) * v
    T_v0 = c0 + (c1 + c2 * s.scenario.v0) * s.scenario.v0
    return float(np.max(np.abs(T_v - T_v0)) / (s.vehicle.m * s.vehicle.r_w))


def torque_scale(s: Setup) -> float:
    """The output torque's scale for the relative tolerance: |T_o|, but at least 5 % of the
    wheel torque gear A gives at T_max (so a light demand does not shrink it to nothing)."""
    gear_A = abs(s.shift.consts["r_A"] * s.shift.consts["F"]) * s.motor.T_max
    return max(abs(s.scenario.T_o), 0.05 * gear_A)


def windowed_jerk(t: np.ndarray, accel: np.ndarray, window: float = JERK_WINDOW) -> float:
    """The largest change of the acceleration over any ``window`` (s), divided by it: the
    jerk a driver feels (an instant's jerk at an element's switch, over a fraction of a
    millisecond, moves the acceleration by nothing a person notices)."""
    grid = np.arange(t[0], t[-1] + 1e-12, 1e-3)
    a = np.interp(grid, t, accel)
    k = max(1, int(round(window / 1e-3)))
    return float(np.max(np.abs(a[k:] - a[:-k])) / (k * 1e-3)) if len(a) > k else 0.0


def lock_offset(w: dict, res) -> float | None:
    """s, when the replay's on-coming element first locks after the witness plans it to
    (negative: before; None where either never does): the open loop's timing at the
    tangential lock (docs/certify.md, "Known failures", item 1)."""
    modes = [p.get("modes", {}).get("B") for p in w["phases"]]
    plan = next((p["start_s"] for p, m, before in zip(w["phases"][1:], modes[1:], modes)
                 if m == "stuck" and before != "stuck"), None)
    lock = next((x.t for x in res.switches if x.element == "B" and x.new == "stuck"), None)
    return None if plan is None or lock is None else float(lock - plan)


def figures(s: Setup, w: dict, res) -> dict:
    """The replay's figures (SI) and the use of every limit, as fractions of the maxima."""
    sc, motor, veh = s.scenario, s.motor, s.vehicle
    drift = road_load_drift(s, res.v)
    smp = {k: np.array(v) for k, v in w["samples"].items() if k != "phase"}
    t = smp["t_s"]
    dt = np.diff(t)
    ok = dt > 1e-9
    rates = {}
    for e, kind in (("A", s.shift.off_kind), ("B", s.shift.on_kind)):
        T = smp[f"T_{e}_Nm"]
        rate = float(np.max(np.abs(np.diff(T)[ok] / dt[ok]))) if ok.any() else 0.0
        if np.any(np.abs(np.diff(T)[~ok]) > 1e-6 * motor.T_max):  # a step at a boundary
            rate = float("inf")
        slip = smp[f"slip_{e}_rad_s"]
        scale = max(motor.T_max, float(np.max(np.abs(T))))
        slipping = np.abs(slip) > STUCK_TOL * (1 + np.abs(smp["motor_speed_rad_s"]))
        against = float(np.max(np.where(slipping, np.maximum(-T * np.sign(slip), 0.0), 0.0)))
        one_way = kind.startswith("one-way")
        if one_way:  # Eq:torqueOWC: T >= 0 stuck, T = 0 freewheeling
            against = max(against, float(np.max(np.maximum(-T, 0.0))),
                          float(np.max(np.where(slipping, np.abs(T), 0.0))))
        rates[e] = {"element": s.shift.off if e == "A" else s.shift.on, "kind": kind,
                    "torque_rate_Nm_s": rate,
                    "torque_rate_use": 0.0 if one_way else rate / veh.dTdt_max,
                    "law_violation_Nm": against, "law_violation_rel": against / scale,
                    "replay_switches": [f"{x.t:.4f} s {x.old}->{x.new} ({x.reason})"
                                        for x in res.switches if x.element == e]}
    T_cmd = res.T_m_command
    # the speed the witness plans: its command is within the motor's limit there; at the
    # replay's speed the motor clips the excess itself, which the output checks then see
    w_plan = np.interp(res.t, t, smp["motor_speed_rad_s"])
    return {
        "on_coming_lock_offset_s": lock_offset(w, res),
        "max_output_torque_deviation_Nm": float(np.max(np.abs(res.T_s - sc.T_o))),
        "output_torque_scale_Nm": torque_scale(s),
        "max_accel_deviation_mps2": float(np.max(np.abs(res.accel - sc.a))),
        "road_load_drift_mps2": drift,
        "max_jerk_mps3": float(np.max(np.abs(res.jerk))),
        "max_jerk_10ms_mps3": windowed_jerk(res.t, res.accel),
        "motor_torque_use": float(np.max(np.abs(T_cmd)) / motor.T_max),
        "motor_power_use": float(np.max(np.abs(T_cmd * w_plan)) / motor.P_max),
        "motor_speed_use": float(np.max(np.abs(res.w_in)) / motor.w_max),
        "motor_clipped_s": float(np.sum(np.diff(res.t) * res.clipped[1:])),
        "max_motor_speed_error_rad_s": float(np.max(np.abs(res.w_in - w_plan))),
        "elements": rates,
        "duration_s": float(res.t[-1]),
        "construction_saturated_s": float(w.get("construction_values", {}).get(
            "construction_saturated_s", 0.0)),
    }


def passes(f: dict) -> dict[str, bool]:
    """Which of :data:`TOLERANCES` the figures ``f`` meet."""
    tol = TOLERANCES
    lim = tol["limit_use"]
    return {
        "construction": f["construction_saturated_s"] == 0.0,
        "output_torque": f["max_output_torque_deviation_Nm"]
        <= tol["output_torque_rel"] * f["output_torque_scale_Nm"],
        "acceleration": f["max_accel_deviation_mps2"]
        <= tol["accel_mps2"],
        "jerk": f["max_jerk_10ms_mps3"] <= tol["jerk_mps3"],
        "motor_torque": f["motor_torque_use"] <= lim,
        "motor_power": f["motor_power_use"] <= lim,
        "motor_speed": f["motor_speed_use"] <= lim,
        "element_rate": all(e["torque_rate_use"] <= lim for e in f["elements"].values()),
        "element_law": all(e["law_violation_rel"] <= tol["direction_rel"]
                           for e in f["elements"].values()),
    }


def certify(s: Setup, w: dict | None) -> dict:
    """Replay the witness ``w`` of a verdict on the setup ``s`` and judge it: ``certified``
    (every check of :func:`passes`), ``checks``, the replay's ``figures`` and the
    ``tolerances``. Without a witness (an infeasible verdict) nothing is replayed."""
    if w is None:
        return {"certified": False, "reason": "no witness (the verdict is not feasible)"}
    try:
        res = replay(s, w)
    except (ValueError, RuntimeError) as err:  # the simulation refused (a tie-up, chatter)
        return {"certified": False, "reason": f"the replay failed: {err}",
                "tolerances": dict(TOLERANCES)}
    f = figures(s, w, res)
    checks = passes(f)
    failed = [k for k, ok in checks.items() if not ok]
    return {"certified": not failed, "checks": checks, "failed": failed, "figures": f,
            "tolerances": dict(TOLERANCES)}


def attach(v, s: Setup) -> dict:
    """Certify the verdict ``v`` (a :class:`~gearsym.numeric.types.Verdict` of the setup
    ``s``) in place: ``values["certified"]`` and ``values["certification"]`` (what
    :func:`certify` returns); the witness then appears in its JSON."""
    c = certify(s, v.witness)
    v.values["certified"] = c["certified"]
    v.values["certification"] = c
    return c


_CHECK_WORDS = {"construction": "the construction within every limit",
                "output_torque": "output torque", "acceleration": "vehicle acceleration",
                "jerk": "vehicle jerk", "motor_torque": "motor torque limit",
                "motor_power": "motor power limit", "motor_speed": "motor speed limit",
                "element_rate": "element torque rate (dTdt_max)",
                "element_law": "element slip-direction / one-way law"}


def text_lines(c: dict) -> list[str]:
    """The certification for ``gearsym check --certify`` (text)."""
    if "figures" not in c:
        return [f"certified: no ({c['reason']})"]
    f, tol = c["figures"], c["tolerances"]
    head = "yes" if c["certified"] else "NO, fails: " + ", ".join(
        _CHECK_WORDS[k] for k in c["failed"])
    out = [f"certified: {head} (the witness replayed by the forward hybrid simulation, "
           f"{f['duration_s']:.3f} s)",
           f"largest output torque deviation: {f['max_output_torque_deviation_Nm']:.3g} N m "
           f"(tolerance {tol['output_torque_rel'] * f['output_torque_scale_Nm']:.3g} N m)",
           f"largest acceleration deviation: {f['max_accel_deviation_mps2']:.3g} m/s^2 "
           f"(tolerance {tol['accel_mps2']:g}; road load held, its real drift "
           f"{f['road_load_drift_mps2']:.3g} m/s^2)",
           f"largest vehicle jerk: {f['max_jerk_10ms_mps3']:.3g} m/s^3 over "
           f"{1e3 * JERK_WINDOW:g} ms (tolerance {tol['jerk_mps3']:g}); "
           f"{f['max_jerk_mps3']:.3g} m/s^3 at an instant",
           f"motor use: torque {100 * f['motor_torque_use']:.1f} %, power "
           f"{100 * f['motor_power_use']:.1f} %, speed {100 * f['motor_speed_use']:.1f} % of "
           "the maxima"]
    for e in f["elements"].values():
        rate = ("one-way, not rate limited" if e["kind"].startswith("one-way") else
                f"torque rate {100 * e['torque_rate_use']:.1f} % of dTdt_max")
        law = "law kept" if e["law_violation_rel"] <= tol["direction_rel"] else \
            f"law violated by {e['law_violation_Nm']:.3g} N m"
        out.append(f"{e['element']} ({e['kind']}): {rate}; {law}")
    return out
