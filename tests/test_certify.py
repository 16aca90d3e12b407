"""Certified verdicts (issue 16, item 1): every feasible verdict's witness, replayed open loop
by the forward hybrid simulation (stick/slip, one-way elements, events), makes the shift
without jerk within every limit.

Independent of the summary the package computes (``certify.figures``): this file reads the
simulation's raw samples (``certify.replay``) and judges them itself,

- the no-jerk output torque by hand, ``T_o = m r_w a + r_w (m g C_r + rho C_d A_f v0^2 / 2)``
  (Definition 1, Eq:forces on a level road), and the wheel torque ``k twist + d twist'`` of
  the simulation against it;
- that the replay holds the road load at its start value (Definition 1's premise, by hand
  from Eq:forces), and the acceleration against the prescribed one;
- the jerk a driver feels, the change of the acceleration over 10 ms;
- the motor's torque, power and speed against the vehicle file's ``T_max``, ``P_max`` and
  ``n_max`` (read here with tomllib), each friction element's planned torque rate against
  its ``dTdt_max``, each element's law (Eq:T1, Eq:torqueOWC) on the plan;
- and that the replay ends locked in gear B, the off-going element released.

The tolerances are docs/certify.md's. ``make test`` runs a fixed-seed sample of cells; the
whole run (every feasible cell of a coarse map of every built-in shift, every
docs/topologies shift and random topologies of tests/topogen.py) is marked ``full``.
"""

from __future__ import annotations

import math
import random
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import tomllib

import gearsym
from gearsym.numeric import certify
from gearsym.numeric.check import check
from gearsym.numeric.setup import setup

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted(str(p) for p in (ROOT / "docs" / "topologies").glob("*.toml"))
BUILTIN = ("dct", "dct-owc", "dbt", "dbt-owc")
VEH = tomllib.loads((resources.files("gearsym") / "vehicles" / "paper.toml").read_text())
SPEEDS = "10:110:6"
AXES = {"accel": "0.25:3:5", "dtd": "-80:100:7"}
# docs/certify.md, "The tolerances"
TORQUE_REL, ACCEL, JERK, LIMIT, LAW = 0.02, 0.02, 0.5, 1e-4, 1e-6


def wheel_load(a: float, v: float, veh: dict = VEH) -> float:
    """Definition 1's T_o at the wheel, by hand (Eq:forces, level road)."""
    road = veh["m"] * veh["g"] * veh["C_r"] + 0.5 * veh["rho"] * veh["C_d"] * veh["A_f"] * v**2
    return veh["m"] * veh["r_w"] * a + veh["r_w"] * road


def felt_jerk(t: np.ndarray, a: np.ndarray, window: float = 0.01) -> float:
    grid = np.arange(t[0], t[-1], 1e-4)
    ag = np.interp(grid, t, a)
    k = int(round(window / 1e-4))
    return float(np.max(np.abs(ag[k:] - ag[:-k]))) / window


def judge(arch: str, shift: str, kmh: float, axis: str, x: float,
          params: dict | None = None) -> list[str]:
    """What is wrong with the replay of this feasible cell's witness (empty: certified);
    ``params`` overrides the paper's vehicle's values (SI)."""
    s = setup(arch, shift, kmh, params=params,
              **({"accel": x} if axis == "accel" else {"dtd_percent": x}))
    v = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    assert v.feasible, (arch, shift, kmh, axis, x, v.reason)
    return judge_witness(s, v.witness, kmh, params)


def judge_witness(s, w: dict, kmh: float, params: dict | None = None) -> list[str]:
    """:func:`judge` of the witness ``w`` of the setup ``s`` (at ``kmh``)."""
    veh = {**VEH, **(params or {})}
    res = certify.replay(s, w)
    sh, sc = s.shift, s.scenario
    bad = []
    T_o = wheel_load(sc.a, kmh / 3.6, veh)
    assert T_o == pytest.approx(sc.T_o, rel=1e-9)  # the scenario's no-jerk value
    T_s = veh["k"] * res.twist + veh["d"] * (res.w_out / sh.consts["F"] - res.w_v)
    scale = max(abs(T_o), 0.05 * abs(sh.consts["r_A"] * sh.consts["F"]) * veh["T_max"])
    if np.max(np.abs(T_s - T_o)) > TORQUE_REL * scale:
        bad.append(f"output torque off by {np.max(np.abs(T_s - T_o)):.3g} N m")
    road0 = wheel_load(0.0, kmh / 3.6, veh)
    if np.max(np.abs(res.T_v - road0)) > 1e-9 * road0:
        bad.append("the replay's road load is not Definition 1's (held at the start speed)")
    if np.max(np.abs(res.accel - sc.a)) > ACCEL:
        bad.append(f"acceleration off by {np.max(np.abs(res.accel - sc.a)):.3g} m/s^2")
    if felt_jerk(res.t, res.accel) > JERK:
        bad.append(f"jerk {felt_jerk(res.t, res.accel):.3g} m/s^3 over 10 ms")
    T_cmd = res.T_m_command
    if np.max(np.abs(T_cmd)) > veh["T_max"] * (1 + LIMIT):
        bad.append(f"motor torque {np.max(np.abs(T_cmd)):.1f} N m")
    # the command against the limit at the speed the witness plans (the motor clips the
    # excess at the replay's own speed; the output torque shows what that costs)
    smp = {k: np.array(val) for k, val in w["samples"].items()}
    P_cmd = np.abs(T_cmd * np.interp(res.t, smp["t_s"], smp["motor_speed_rad_s"]))
    if np.max(P_cmd) > veh["P_max"] * (1 + LIMIT):
        bad.append(f"motor power {np.max(P_cmd):.0f} W")
    if np.max(np.abs(res.w_in)) > veh["n_max"] * 2 * math.pi / 60 * (1 + LIMIT):
        bad.append(f"motor speed {np.max(np.abs(res.w_in)):.1f} rad/s")
    dt = np.diff(smp["t_s"])
    for e, kind in (("A", sh.off_kind), ("B", sh.on_kind)):
        T, slip = smp[f"T_{e}_Nm"], smp[f"slip_{e}_rad_s"]
        tol = LAW * max(veh["T_max"], np.max(np.abs(T)))
        slipping = np.abs(slip) > 1e-6 * (1 + np.abs(smp["motor_speed_rad_s"]))
        if kind.startswith("one-way"):
            if np.any(T < -tol) or np.any(slipping & (np.abs(T) > tol)):
                bad.append(f"one-way element {e} carries torque it cannot")
        else:
            rate = np.abs(np.diff(T)[dt > 1e-9] / dt[dt > 1e-9])
            if rate.size and rate.max() > veh["dTdt_max"] * (1 + LIMIT):
                bad.append(f"element {e} torque rate {rate.max():.0f} N m/s")
            if np.any(slipping & (T * np.sign(slip) < -tol)):
                bad.append(f"element {e} carries torque against its slip")
    if res.modes[-1][1] != "stuck" or res.modes[-1][0] == "stuck":
        bad.append(f"the replay ends in modes {tuple(res.modes[-1])}, not in gear B")
    if abs(res.T_A[-1]) > 1e-6 * veh["T_max"]:
        bad.append(f"the off-going element still carries {res.T_A[-1]:.3g} N m")
    return bad


def feasible_cells(arch: str, shift: str, axis: str, speeds: str = SPEEDS,
                   adjacent: bool = False):
    """The feasible cells (shift, km/h, value) of the coarse map; ``adjacent``: only the
    shifts between neighbouring forward gears (n:n+1 and n+1:n)."""
    maps = gearsym.map(arch, shift, speed_kmh=speeds, boundary=False, figures=False,
                       **{axis: AXES[axis]})
    maps = maps if isinstance(maps, dict) else {maps.shift: maps}
    return [(name, float(v), float(x)) for name, m in maps.items()
            if "R" not in name.split(":") and (not adjacent or _neighbours(name))
            for i, v in enumerate(m.speed_kmh) for j, x in enumerate(m.values)
            if m.feasible[i, j] == 1.0]


def _neighbours(name: str) -> bool:
    a, b = name.split(":")
    return a.isdigit() and b.isdigit() and abs(int(a) - int(b)) == 1


#: ``make test``'s sample: (arch, shift, axis) with a fixed seed; the cells are drawn from
#: 20-70 km/h (no map is computed: a draw that is not feasible is drawn again).
def _known(reason: str):
    """A cell the replay shows wrong, not fixed in time (docs/certify.md, "Known failures"):
    strict, so that its fix is noticed."""
    return pytest.mark.xfail(strict=True, reason=reason)


SAMPLE = [("dct", "1:2", "dtd"), ("dct-owc", "1:2", "accel"),
          ("dbt", "1:2", "accel"),
          ("dct", "2:1", "accel"),
          # Theorem 3 in a coupled set: the off-going brake released within dTdt_max
          ("dbt-owc", "2:1", "dtd"),
          ("dct", "1:2", "brake"), ("dbt", "1:2", "brake")]


def draw(arch: str, shift: str, axis: str, seed: int = 16, name: str | None = None):
    """A feasible cell of ``arch``'s shift, fixed by the seed and ``name`` (default ``arch``;
    a file written to a temporary folder needs a name that does not change)."""
    rng = random.Random(f"{seed}{name or arch}{shift}{axis}")
    for _ in range(50):
        kmh = rng.choice((20.0, 30.0, 40.0, 50.0, 60.0, 70.0))
        if axis == "accel":
            x = rng.choice((0.25, 0.5, 0.75, 1.0, 1.5))
        else:
            x = rng.choice((-60.0, -30.0) if axis == "brake" else (10.0, 40.0, 70.0))
        key = "accel" if axis == "accel" else "dtd"
        s = setup(arch, shift, kmh, **({"accel": x} if key == "accel" else {"dtd_percent": x}))
        if check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max).feasible:
            return kmh, key, x
    raise AssertionError(f"no feasible cell drawn for {arch} {shift} {axis}")


@pytest.mark.parametrize("arch,shift,axis", SAMPLE)
def test_a_feasible_cell_certifies(arch, shift, axis):
    kmh, key, x = draw(arch, shift, axis)
    assert judge(arch, shift, kmh, key, x) == [], (arch, shift, kmh, key, x)


@pytest.mark.parametrize("kmh,axis,x", [(70.0, "dtd", 10.0), (20.0, "accel", 0.3)])
def test_a_coupled_speed_phase_that_releases_certifies(kmh, axis, x):
    """dbt 1:2 at low demand: the motor's ramp brings the off-going brake's torque to zero in
    the speed phase (its torque follows the motor's); the witness hands over there, with no
    torque phase, and its replay is a shift within every limit and law."""
    assert judge("dbt", "1:2", kmh, axis, x) == []
    s = setup("dbt", "1:2", kmh, **({"accel": x} if axis == "accel" else {"dtd_percent": x}))
    w = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max).witness
    assert [p["name"] for p in w["phases"]] == ["speed", "inertia", "gear B"]


def drift_free(kmh: float) -> dict:
    """The paper's vehicle with its aerodynamic drag at ``kmh`` folded into the rolling
    resistance: the same road load there, hence the same scenario and verdict, but one that
    does not change with speed, as Definition 1 freezes it."""
    v = kmh / 3.6
    drag = 0.5 * VEH["rho"] * VEH["C_d"] * VEH["A_f"] * v**2
    return {"C_d": 0.0, "C_r": VEH["C_r"] + drag / (VEH["m"] * VEH["g"])}


#: The wait at the motor speed limit (docs/certify.md): the dct 2:1 at 90 km/h, Theorem 3 at
#: 10 % (its one such cell of the coarse map) and a braking downshift drawn from the map's.
WAIT_CELLS = [10.0, random.Random("16wait").choice((-80.0, -50.0, -20.0))]


@pytest.mark.parametrize("vehicle", ["drift-free", "paper"])
@pytest.mark.parametrize("dtd", WAIT_CELLS)
def test_the_wait_at_the_speed_limit_certifies(dtd, vehicle):
    """At 90 km/h gear 1 turns above n_max; the verdict holds the motor there until the
    slowing vehicle brings gear-1 speed down to it, at the time a hand formula gives, and the
    witness waits there and certifies (the replay holds the road load as Definition 1 does;
    the drift-free vehicle has no speed-dependent road load at all)."""
    kmh = 90.0
    params = drift_free(kmh) if vehicle == "drift-free" else None
    s = setup("dct", "2:1", kmh, dtd_percent=dtd, params=params)
    sh, sc = s.shift, s.scenario
    v = check(sh, sc, s.motor, 0.2, s.vehicle.dTdt_max)
    assert v.feasible and v.theorem == ("3" if dtd > 0 else "regen")
    w_max = VEH["n_max"] * 2 * math.pi / 60
    w_out = lambda t: (kmh / 3.6 + sc.a * t) / VEH["r_w"] * sh.consts["F"]  # noqa: E731
    t_h = (w_max / sh.consts["r_B"] - w_out(0.0) * 1) / (sc.a / VEH["r_w"] * sh.consts["F"])
    assert sh.consts["r_B"] * w_out(0.0) > w_max and t_h > 1.0
    assert v.values["sync_time_s"] == pytest.approx(t_h, rel=1e-4)
    wait = next(p for p in v.witness["phases"] if p["name"] == "wait")
    smp = v.witness["samples"]
    speeds = [x for x, p in zip(smp["motor_speed_rad_s"], smp["phase"]) if p == "wait"]
    assert w_max * (1 - 2e-3) <= min(speeds) <= max(speeds) <= w_max
    assert t_h - 0.5 < wait["end_s"] < t_h
    assert judge("dct", "2:1", kmh, "dtd", dtd, params) == [], (dtd, vehicle)


def test_theorem3_releases_the_off_going_brake_within_its_rate():
    """dbt-owc 2:1 at 60 km/h, 40 % (Theorem 3, a coupled set): the off-going brake starts
    at its gear-A reaction, the scenario's T_A0 (by hand: Definition 1's T_o and the gear-A
    steady state are the scenario's), and reaches 0 no faster than dTdt_max: the witness's
    first samples, not a step in its first millisecond (once 28.7 kN m/s)."""
    s = setup("dbt-owc", "2:1", 60.0, dtd_percent=40.0)
    w = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max).witness
    smp = {k: np.array(v) for k, v in w["samples"].items()}
    assert smp["T_A_Nm"][0] == pytest.approx(s.scenario.T_A0, rel=1e-9)
    assert abs(s.scenario.T_A0) > 20.0  # more than 1 ms of dTdt_max
    t_zero = smp["t_s"][np.argmax(np.abs(smp["T_A_Nm"]) < 1e-9)]
    assert t_zero >= abs(s.scenario.T_A0) / VEH["dTdt_max"]
    assert judge("dbt-owc", "2:1", 60.0, "dtd", 40.0) == []


@pytest.mark.parametrize("source,shift,kmh,axis,x", [
    ("simpson", "2:1", 10.0, "dtd", 10.0), ("ravigneaux", "3:2", 10.0, "accel", 0.25),
    ("zf8hp", "6:5", 10.0, "dtd", 70.0), ("zf8hp", "5:4", 10.0, "dtd", 10.0)])
def test_a_short_synchronisation_does_not_overshoot_gear_b(source, shift, kmh, axis, x):
    """A short inertia phase (Simpson 2:1 at 10 km/h, 10 %: 80 ms): the input comes up to
    gear-B speed from below and never passes it (the on-coming brake's slip keeps its sign
    until it locks); gear B's ratio read from the witness itself, its last phase stuck in
    gear B. The approach's bend moves the off-going element's torque as fast as 1 / gap^2
    (Ravigneaux 3:2 at 10 km/h, 0.25 m/s^2: once 21 kN m/s; the 8HP's 6:5 at 10 km/h, 70 %,
    a 10 ms inertia phase: 54 kN m/s); the judge checks its rate. The 8HP's 5:4 at 10 km/h,
    10 % synchronises in 8 ms: its approach was once held to 4 ms, longer than the monotone
    bound (1.4 ms), passed gear-B speed by 0.19 rad/s, was sampled at 1 ms, and the replay's
    on-coming clutch locked 9 ms late (11.2 N m off)."""
    arch = str(ROOT / "docs" / "topologies" / f"{source}.toml")
    s = setup(arch, shift, kmh, **({"accel": x} if axis == "accel" else {"dtd_percent": x}))
    w = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max).witness
    smp = {k: np.array(v) for k, v in w["samples"].items()}
    w_in, w_out, ph = smp["motor_speed_rad_s"], smp["output_speed_rad_s"], smp["phase"]
    r_B = np.median(w_in[ph == "gear B"] / w_out[ph == "gear B"])
    before = np.isin(ph, ("release", "inertia", "approach"))
    assert np.max(w_in[before] - r_B * w_out[before]) <= 1e-6 * r_B * w_out[before].max()
    assert judge(arch, shift, kmh, axis, x) == []


@pytest.mark.parametrize("shift,kmh,x", [("1:2", 50.0, 10.0), ("2:1", 30.0, 40.0)])
def test_a_random_topology_locks_on_time(shift, kmh, x, tmp_path):
    """Random topology 3 of tests/topogen.py: Theorem 2's upshift at 50 km/h, 10 % (the
    motor's ramp ends 1.45 ms into the speed phase: evenly spaced witness samples dropped
    that kink, the replay's input ran 0.24 rad/s below the plan and the on-coming brake
    locked 2.8 ms early, 4.6 N m off) and Theorem 3's downshift at 30 km/h, 40 % (the
    off-going brake slips from the first instant, its capacity falling from its reaction;
    the simulation held it stuck until its next restart, 0.23 ms, and the input lagged by
    0.03 rad/s): both certify, the on-coming element locking within 1 ms of the plan."""
    arch = _topogen_file(tmp_path, 3)
    assert judge(arch, shift, kmh, "dtd", x) == []
    s = setup(arch, shift, kmh, dtd_percent=x)
    w = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max).witness
    plan = next(p["start_s"] for p, q in zip(w["phases"][1:], w["phases"])
                if p["modes"]["B"] == "stuck" and q["modes"]["B"] != "stuck")
    res = certify.replay(s, w)
    lock = [x.t for x in res.switches if x.element == "B" and x.new == "stuck"]
    assert len(lock) == 1 and abs(lock[0] - plan) < 1e-3, (lock, plan)


def test_a_one_way_brake_locking_at_zero_reaction_does_not_chatter():
    """dbt-owc 2:1 at 10 km/h, 0.9375 m/s^2 (Theorem 3): the approach brings the on-coming
    one-way brake to gear-B speed tangentially, so it locks at a reaction of zero (3 us
    before the plan); the torque phase's extrapolated start once stepped the motor torque by
    2.3e-4 N m, the reaction went to -6.7e-5 N m, and the brake was freed and locked again
    at the same instant 10000 times. The replay runs through and certifies."""
    assert judge("dbt-owc", "2:1", 10.0, "accel", 0.9375) == []


#: the dbt 2:1's braking downshift where gear 1 turns above n_max (90 km/h; a demand drawn)
#: and where a smooth inertia phase of 1 s breaks the motor's power limit (70 km/h, -50 %)
BRAKING_DOWN = [(90.0, random.Random("16dbt-brake").choice((-80.0, -50.0, -20.0))),
                (70.0, -50.0)]


@pytest.mark.parametrize("kmh,dtd", BRAKING_DOWN)
def test_a_coupled_braking_downshift_certifies(kmh, dtd):
    """The dbt 2:1 braking downshift: the on-coming brake's torque follows the motor's, so
    neither the inertia phase's start nor the wait at n_max may step the motor torque; the
    witness ramps both within dTdt_max (once 130-190 kN m/s), and at 70 km/h follows the
    verdict's inertia law (once 207 kW, over P_max)."""
    assert judge("dbt", "2:1", kmh, "dtd", dtd) == []


@pytest.mark.full
def test_a_long_wait_at_the_speed_limit_is_built_in_seconds():
    """dbt-owc 2:1 at 110 km/h, 40 %: Theorem 3 synchronises after 56.8 s, most of it the
    wait at n_max; the witness (once minutes and 1.8 GB) and its replay certify within the
    full run's per-cell CPU cap."""
    import time

    t0 = time.process_time()
    assert judge("dbt-owc", "2:1", 110.0, "dtd", 40.0) == []
    assert time.process_time() - t0 < CELL_CPU


def test_an_element_unlocking_at_zero_torque_does_not_chatter():
    """Simpson 3:1 at 10 km/h, -80 % (a braking downshift): the off-going clutch ends its
    torque phase stuck at zero torque and opens with a capacity of zero; its slip leaves zero
    the way its reaction's rounding does not say, which once stalled the simulation at
    10 000 switches at t = 0.2 s. The replay runs through and certifies."""
    simpson = str(ROOT / "docs" / "topologies" / "simpson.toml")
    assert judge(simpson, "3:1", 10.0, "dtd", -80.0) == []


@pytest.mark.parametrize("seed,shift,kmh,axis,x", [(13, "2:1", 10.0, "accel", 0.25),
                                                  (4, "3:1", 30.0, "dtd", 40.0)])
def test_an_element_whose_slip_returns_both_ways_sticks(seed, shift, kmh, axis, x, tmp_path):
    """Random topology 13's 2:1 (clutch to clutch) and 4's 3:1 (brake to a one-way clutch),
    Theorem 3: the on-coming element reaches zero slip at gear-B speed as the torque phase
    starts, with a capacity rising from 0 (13) or a reaction at 0 (4), and the replay's
    reaction a few 1e-6 N m beyond it; slipping either way (friction) or freewheeling (one-way)
    its slip at once went back, and the simulation stalled there at 10 000 switches. It now
    sticks, and the replay certifies. 4's 3:1 is blocked now (gear 2's one-way clutch E1,
    engaged in neither gear of it, would lock: item 20), so its witness is built directly."""
    arch = _topogen_file(tmp_path, seed, idle_friction=True)
    if seed == 13:
        assert judge(arch, shift, kmh, axis, x) == []
        return
    s = setup(arch, shift, kmh, dtd_percent=x)
    assert check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max).feasible is False
    w = certify.witness(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    assert judge_witness(s, w, kmh) == []


def test_a_braking_upshift_onto_a_one_way_element_certifies(tmp_path):
    """Random topology 13's 1:3 (clutch E2 to the one-way brake E7) at 30 km/h, -20 %, a
    braking upshift: a slipping one-way element carries nothing (Eq:torqueOWC), so the
    witness's inertia phase leaves it open (the motor and the off-going clutch bring the input
    down) and it carries only once locked at gear-B speed. The replay certifies (it was
    1.0 kN m off, with 152 N m on the slipping one-way brake)."""
    arch = _topogen_file(tmp_path, 13)
    assert judge(arch, "1:3", 30.0, "dtd", -20.0) == []


def test_a_release_ramp_from_the_stuck_torque_breaks_loose_at_once(tmp_path):
    """Random topology 4's 3:1 (brake E4 to the one-way clutch E3) at 10 km/h, 10 %: the
    Theorem 3 witness's release ramp starts with the off-going brake's capacity at its stuck
    reaction, the reaction then leaving it. The replay kept the brake stuck until the next
    sample (0.48 ms; 1.72 N m off), as the reaction started a rounding above the capacity,
    where no crossing is seen. The cell is blocked now (its idle one-way clutch E1 would
    lock), so its witness is built directly; its replay certifies."""
    s = setup(_topogen_file(tmp_path, 4), "3:1", 10.0, dtd_percent=10.0)
    w = certify.witness(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    assert w["phases"][0]["name"] == "release"
    assert judge_witness(s, w, 10.0) == []


def test_the_summary_agrees_with_the_raw_replay():
    """``check --certify``'s figures are the raw replay's (one cell, the README's)."""
    v = gearsym.check("dct", "up", speed_kmh=65, accel=1.0, certify=True)
    c = v.values["certification"]
    assert v.values["certified"] is True and c["failed"] == []
    s = setup("dct", "up", 65, accel=1.0)
    res = certify.replay(s, v.witness)
    assert c["figures"]["max_accel_deviation_mps2"] == pytest.approx(
        np.max(np.abs(res.accel - 1.0)), rel=1e-6)
    assert c["figures"]["max_jerk_10ms_mps3"] == pytest.approx(
        felt_jerk(res.t, res.accel), rel=0.05, abs=1e-3)
    assert len(v.witness["samples"]["t_s"]) <= certify.MAX_SAMPLES + 2
    d = v.to_dict()
    assert d["witness"]["phases"][0]["start_s"] == 0.0 and d["certified"] is True


def test_an_infeasible_verdict_has_no_witness():
    v = gearsym.check("dct-owc", "up", speed_kmh=65, accel=1.0, certify=True)
    assert v.feasible is False and v.witness is None
    assert v.values["certified"] is False and "witness" not in v.to_dict()


def test_a_broken_witness_does_not_certify():
    """The replay catches a wrong witness: the dct upshift's off-going clutch torque 10 %
    short in the speed phase (its capacity: the output torque then sags)."""
    s = setup("dct", "up", 65, accel=1.0)
    v = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    w = v.witness
    smp = w["samples"]
    short = {**w, "samples": {**smp, "T_A_Nm": [0.9 * T if p == "speed" else T for T, p in
                                                zip(smp["T_A_Nm"], smp["phase"])]}}
    c = certify.certify(s, short)
    assert not c["certified"] and "output_torque" in c["failed"]


def _topogen_file(tmp: Path, seed: int, idle_friction: bool = False) -> str:
    """Random topology ``seed`` written to ``tmp``; ``idle_friction``: its one-way elements
    of no gear made friction ones (:func:`topogen.idle_one_way_as_friction`)."""
    from topogen import generate, idle_one_way_as_friction

    p = tmp / f"random{seed}.toml"
    text = generate(seed).text
    p.write_text(idle_one_way_as_friction(text) if idle_friction else text)
    return str(p)


def _topogen_files(tmp: Path, n: int) -> list[str]:
    return [_topogen_file(tmp, seed) for seed in range(n)]


def gear_speeds(topo: dict, gear: str) -> dict[str, float]:
    """Every shaft's speed in ``gear`` of a topology file (read with tomllib) at an output
    speed of 1 rad/s, by hand: Willis's equation of each planetary set (simple:
    ``Z_s (w_s - w_c) = -Z_r (w_r - w_c)``, double-pinion: ``+Z_r``), each mesh's
    ``w_a = ratio w_b``, the housing at 0 and the gear's elements stuck."""
    shafts = ["housing", *topo["shafts"]]
    col = {n: i for i, n in enumerate(shafts)}
    par = topo.get("parameters", {})
    rows, rhs = [], []

    def eq(coef: dict, b: float = 0.0):
        row = np.zeros(len(shafts))
        for n, c in coef.items():
            row[col[n]] += c
        rows.append(row)
        rhs.append(b)

    eq({"housing": 1.0})
    eq({next(n for n, v in topo["shafts"].items() if v.get("role") == "output"): 1.0}, 1.0)
    for p in topo.get("planetary", []):
        zs, zr = p["teeth"]["sun"], p["teeth"]["ring"]
        zr = zr if p.get("type") == "double-pinion" else -zr
        eq({p["sun"]: zs, p["ring"]: -zr, p["carrier"]: zr - zs})
    for m in topo.get("mesh", []):
        ratio = m["ratio"]
        eq({m["a"]: 1.0, m["b"]: -float(par.get(ratio, ratio))})
    for e in topo["gears"][gear]:
        el = topo["elements"][e]
        eq({"housing" if "shaft" in el else el["a"]: 1.0, el.get("shaft", el.get("b")): -1.0})
    w = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
    return dict(zip(shafts, w))


def one_way_slip(topo: dict, element: str, gear: str) -> float:
    """The slip ``w_a - w_b`` of ``element`` in ``gear`` at an output speed of 1 rad/s (a
    brake's ``a`` is the housing)."""
    el, w = topo["elements"][element], gear_speeds(topo, gear)
    return (0.0 if "shaft" in el else w[el["a"]]) - w[el.get("shaft", el.get("b"))]


def random0_without_idle_lock() -> str:
    """Random topology 0 of tests/topogen.py with its one-way clutch E2 (input to s2, engaged
    in no gear; it slips forward in gears 1 and 2, so it would lock both) made a friction
    clutch: the C-forms are the same, and E6 alone can lock a gear."""
    from topogen import generate, idle_one_way_as_friction

    idle = 'E2 = { kind = "one-way-clutch", a = "input", b = "s2" }'
    text = generate(0).text
    assert idle in text
    out = idle_one_way_as_friction(text)
    assert idle.replace("one-way-clutch", "clutch") in out
    return out


@pytest.mark.parametrize("m1", [3.2, 2.8])
def test_a_gear_whose_one_way_element_would_lock_is_not_feasible(m1, tmp_path):
    """Random topology 0 of tests/topogen.py (its idle E2 a friction clutch,
    :func:`random0_without_idle_lock`): gear 1 is its one-way clutch E6, gear 2 the
    brake E3. At its own mesh ratio (m1 = 3.2) E6 would slip forward in gear 2 (slip > 0
    cannot occur, Eq:torqueOWC: it locks), so neither 1:2 nor 2:1 can be made, in check and
    map alike; at m1 = 2.8 E6 overruns in gear 2 and the verdicts are the theorems'."""
    text = random0_without_idle_lock().replace("m1 = 3.2", f"m1 = {m1}")
    topo = tomllib.loads(text)
    assert topo["gears"]["1"] == ["E6"] and topo["gears"]["2"] == ["E3"]
    p = tmp_path / "random0.toml"
    p.write_text(text)
    locks = one_way_slip(topo, "E6", "2") > 1e-9
    assert locks == (m1 == 3.2)
    for shift in ("1:2", "2:1"):
        m = gearsym.map(str(p), shift, speed_kmh="10:110:6", dtd="-80:100:7",
                        boundary=False, figures=False)
        blocked = m["binding"] == "one-way element locks in a gear"
        assert np.all(blocked) == locks and np.any(blocked) == locks
        if locks:
            assert np.all(m.feasible == 0.0)
        else:
            assert np.any(m.feasible == 1.0)
        for kmh, x in ((30.0, 40.0), (70.0, -50.0)):
            v = gearsym.check(str(p), shift, speed_kmh=kmh, dtd=x)
            assert (v.values.get("blocked_by") == "one-way element locks in a gear") == locks
            if locks:
                assert v.feasible is False and "E6" in v.reason


#: ``make test``'s sample of the other shifts: a docs/topologies file and a random topology
#: of tests/topogen.py (``topogen:seed``), drawn as :data:`SAMPLE`'s cells.
OTHER_SAMPLE = [("simpson", "2:3", "accel"), ("topogen:2", "1:2", "dtd"),
                # random topologies of the hunt (docs/certify.md, "Random topologies hunted")
                ("topogen:10", "2:1", "dtd"), ("topogen:14", "2:1", "dtd"),
                ("topogen:8", "2:1", "brake")]


@pytest.mark.parametrize("source,shift,axis", OTHER_SAMPLE)
def test_a_cell_of_another_topology_certifies(source, shift, axis, tmp_path):
    if source.startswith("topogen:"):  # the hunted cells: on their kinematics, no idle lock
        arch = _topogen_file(tmp_path, int(source.split(":")[1]), idle_friction=True)
    else:
        arch = str(ROOT / "docs" / "topologies" / f"{source}.toml")
    kmh, key, x = draw(arch, shift, axis, name=source)
    assert judge(arch, shift, kmh, key, x) == [], (source, shift, kmh, key, x)


#: the docs/topologies files' map in the full run: the shifts between neighbouring gears
#: (the Simpson set's 4 of 6, the 8HP's 14 of 36) on a coarser speed axis; every shift of
#: the finer map is ~1200 cells for the 8HP alone (docs/certify.md, "Results")
DOCS_SPEEDS = "10:100:4"
#: s of CPU a cell may take: a witness whose construction runs for minutes is a failure of
#: its own (``check --certify`` would hang on it), and would stall the run
CELL_CPU = 60.0


class _TooLong(Exception):
    pass


def _judge_in_time(*cell) -> list[str]:
    import signal

    if not hasattr(signal, "setitimer"):
        return judge(*cell)

    def stop(signum, frame):
        raise _TooLong

    old = signal.signal(signal.SIGVTALRM, stop)
    signal.setitimer(signal.ITIMER_VIRTUAL, CELL_CPU)
    try:
        return judge(*cell)
    except _TooLong:
        return [f"the witness and its replay took over {CELL_CPU:g} s of CPU"]
    finally:
        signal.setitimer(signal.ITIMER_VIRTUAL, 0)
        signal.signal(signal.SIGVTALRM, old)


@pytest.mark.full
@pytest.mark.parametrize("arch", [*BUILTIN, *DOCS, "topogen"])
@pytest.mark.parametrize("axis", list(AXES))
def test_every_feasible_cell_certifies(arch, axis, tmp_path):
    """Every feasible cell of the coarse map of every built-in shift and of 4 random
    topologies, and of the docs/topologies files' neighbouring shifts: 0 failures."""
    archs = _topogen_files(tmp_path, 4) if arch == "topogen" else [arch]
    failures, n = [], 0
    for a in archs:
        shifts = ("1:2", "2:1") if a in BUILTIN else ("all",)
        docs = a in DOCS
        for shift in shifts:
            for name, kmh, x in feasible_cells(a, shift, axis, DOCS_SPEEDS if docs else SPEEDS,
                                               adjacent=docs):
                n += 1
                bad = _judge_in_time(a, name, kmh, axis, x)
                if bad:
                    failures.append((Path(a).stem, name, kmh, x, bad))
    assert n > 0
    assert failures == [], f"{len(failures)} of {n} cells fail: {failures[:5]}"


#: random topologies of tests/topogen.py hunted after the first four (docs/certify.md,
#: "Random topologies hunted")
HUNTED = range(4, 24)


@pytest.mark.full
@pytest.mark.parametrize("seed", HUNTED)
@pytest.mark.parametrize("axis", list(AXES))
def test_every_feasible_cell_of_a_hunted_random_topology_certifies(seed, axis, tmp_path):
    """Every feasible cell of every shift in motion of random topology ``seed`` at
    10:110:6 km/h; a seed with none (every cell blocked, infeasible or without a verdict)
    passes."""
    a = _topogen_file(tmp_path, seed)
    failures = [(name, kmh, x, bad) for name, kmh, x in feasible_cells(a, "all", axis)
                if (bad := _judge_in_time(a, name, kmh, axis, x))]
    assert failures == [], f"{len(failures)} cells fail: {failures[:5]}"


def test_the_trajectory_draws_the_witness(capsys):
    """``trajectory --witness`` is the witness of ``check`` (same samples), and every witness
    sample lies on the millisecond trajectory of ``trajectory`` (the same construction)."""
    import json

    from gearsym.cli import main

    args = ["dct", "--shift", "up", "--speed", "65", "--accel", "1"]
    assert main(["trajectory", *args, "--witness", "--format", "json"]) == 0
    cols = json.loads(capsys.readouterr().out)["columns"]
    assert main(["trajectory", *args, "--format", "json"]) == 0
    full = json.loads(capsys.readouterr().out)["columns"]
    w = gearsym.check("dct", "up", speed_kmh=65, accel=1.0).witness
    assert np.allclose(cols["t_shift_s"], w["samples"]["t_s"])
    assert np.allclose(cols["T_m_Nm"], w["samples"]["motor_torque_Nm"])
    t, tf = np.array(w["samples"]["t_s"]), np.array(full["t_shift_s"])
    inner = np.isin(np.round(t, 12), np.round(tf, 12))  # the samples taken, not the
    assert inner.sum() > 0.9 * len(t)                   # extrapolated phase starts
    for key, col in (("motor_speed_rad_s", "w_in_rad_s"), ("T_B_Nm", "T_B_Nm")):
        ref = {round(a, 12): b for a, b in zip(tf, full[col])}
        got = np.array(w["samples"][key])[inner]
        assert np.allclose(got, [ref[round(x, 12)] for x in t[inner]], rtol=1e-9, atol=1e-9)
