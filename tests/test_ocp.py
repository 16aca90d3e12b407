"""The optimal-control oracle (issue 16.2) against hand computations from the paper.

Every reference here is written from the paper's equations for the parallel-shaft
transmission (Eq:dct1, Eq:dct2 with the friction law Eq:T1 and the one-way law
Eq:torqueOWC), Definition 1's no-jerk trajectory and the vehicle load of section 2.1, with the
built-in parameters typed in from dct.toml / dct-owc.toml and the paper's vehicle:

    I_m w_m'   = -c_m w_m + T_m - T_1 - T_2                 (Eq:dct1)
    I_out a_o  = -c_o w_out - T_o + i_1 T_1 + i_2 T_2       (Eq:dct2), a_o = a / r_w

- Theorem 1 (one-way clutch 1, Eq:Pttr): at the end of the torque transfer T_1 = 0 and the
  motor still turns at i_1 w_out, so T_2 = (I_out a_o + c_o w_out + T_o) / i_2 and
  T_m = I_m i_1 a_o + c_m i_1 w_out + T_2; the power T_m i_1 w_out is needed. The oracle
  must find a shift when P_max is 3 % above it and none when 3 % below.
- A witness of the oracle is replayed here: Eq:dct2 at every sample, Eq:dct1 integrated by
  scipy from its sampled torques, the motor limits, the slip-direction law, the torque-rate
  limit, the start in gear 1 and the end locked in gear 2.
- A downshift the theorems leave without a verdict (the motor leaves the torque-limited
  region before it synchronises): a construction written here (T_1 = 0, T_m = T_avail(w_m),
  integrated until w_m = i_1 w_out, then gear 1 must carry the demand) proves the shift
  possible, so the oracle must find one.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _power import peak_interpolated_power
from scipy.integrate import solve_ivp

import gearsym

pytest.importorskip("casadi")


# dct.toml / dct-owc.toml and the paper's vehicle (vehicles/paper.toml), typed in
I_m, I_out, c_m, c_o, i1, i2 = 0.3, 0.05, 0.02, 0.04, 12.0, 6.0
m, r_w, A_f, C_d, C_r, rho, g = 6500.0, 0.3, 6.0, 0.7, 0.007, 1.2, 9.81
P_max, T_max, w_max, dTdt = 200e3, 450.0, 8000 * 2 * math.pi / 60, 20000.0


def load(v_kmh: float, a: float) -> tuple[float, float, float]:
    """(w_out0, a_out, T_o) of Definition 1 (final drive 1 in dct)."""
    v = v_kmh / 3.6
    T_o = m * a * r_w + r_w * (0.5 * rho * C_d * A_f * v * v + C_r * m * g)
    return v / r_w, a / r_w, T_o


def theorem1_power(v_kmh: float, a: float, t_tr: float = 0.2) -> float:
    w0, a_o, T_o = load(v_kmh, a)
    w_out = w0 + a_o * t_tr
    T_2 = (I_out * a_o + c_o * w_out + T_o) / i2
    T_m = I_m * i1 * a_o + c_m * i1 * w_out + T_2
    return T_m * i1 * w_out


@pytest.mark.parametrize("factor, found", [(1.03, True), (0.97, False)])
def test_one_way_upshift_needs_the_power_of_eq_pttr(factor, found):
    P = theorem1_power(65.0, 1.0)
    assert 2.5e5 < P < 3.5e5  # the paper's scenario 1 is beyond its 200 kW motor
    v = gearsym.check("dct-owc", "up", speed_kmh=65.0, accel=1.0, method="ocp",
                      params={"P_max": factor * P})
    assert v.feasible is found, v.reason
    assert v.values["method"] == "ocp"
    if not found:  # the reason names the power limit or the residual it leaves
        assert "evidence, not proof" in v.reason
        assert v.values["witness"] is None


def speed_and_motor(s: dict, rhs_of) -> None:
    """The witness's motor speed against its input equation integrated phase by phase from
    the sampled torques (linear between samples; the motor torque may jump where a phase
    starts; ``rhs_of(sel)`` is the equation on the samples ``sel``), from the speed the
    replay reached; and the motor within T_max, P_max and n_max at every sample."""
    t, Tm, w = (np.array(s[k]) for k in ("t_s", "motor_torque_Nm", "motor_speed_rad_s"))
    phase = np.array(s["phase"])
    w_replay = w[0]
    for name in dict.fromkeys(s["phase"]):
        sel = phase == name
        tt = t[sel]
        assert w[sel][0] == pytest.approx(w_replay, abs=1e-3 * w.max())
        if tt[-1] - tt[0] < 1e-9:
            continue
        sol = solve_ivp(rhs_of(sel), (tt[0], tt[-1]), [w[sel][0]], t_eval=tt, rtol=1e-10,
                        atol=1e-8, max_step=(tt[-1] - tt[0]) / 50)
        assert np.abs(sol.y[0] - w[sel]).max() < 1e-3 * w.max(), name
        w_replay = sol.y[0][-1]
    assert np.all(np.abs(Tm) <= T_max * (1 + 1e-6))
    assert np.all(np.abs(Tm * w) <= P_max * (1 + 1e-6))
    assert np.all(np.abs(w) <= w_max * (1 + 1e-6))


def replay(witness: dict, v_kmh: float, a: float, gear_a: float, gear_b: float) -> None:
    """Check a dct witness (A = clutch of gear_a, B = clutch of gear_b) from the paper."""
    s = witness["samples"]
    t, Tm, w = (np.array(s[k]) for k in ("t_s", "motor_torque_Nm", "motor_speed_rad_s"))
    TA, TB = np.array(s["T_A_Nm"]), np.array(s["T_B_Nm"])
    T1, T2 = (TA, TB) if gear_a == i1 else (TB, TA)
    w0, a_o, T_o = load(v_kmh, a)
    w_out = w0 + a_o * t
    scale = max(T_max, abs(T1).max(), abs(T2).max())
    # Definition 1 through Eq:dct2 at every sample
    assert np.abs(I_out * a_o + c_o * w_out + T_o - i1 * T1 - i2 * T2).max() < 1e-5 * scale
    # Eq:dct1 integrated phase by phase from the sampled torques (linear between samples;
    # the motor torque may jump where a phase starts), from the speed the replay reached
    u = Tm - T1 - T2
    speed_and_motor(s, lambda sel: lambda x, y: [
        (-c_m * y[0] + np.interp(x, t[sel], u[sel])) / I_m])
    # the friction law: a slipping clutch carries the sign of its slip (Eq:T1)
    for T, r in ((T1, i1), (T2, i2)):
        slip = w - r * w_out
        tol = 1e-6 * scale
        assert np.all((np.abs(slip) < 1e-5 * w.max()) | (T * np.sign(slip) >= -tol))
    # the torque-rate limit
    dt = np.diff(t)
    ok = dt > 1e-12
    for T in (T1, T2):
        assert np.all(np.abs(np.diff(T))[ok] <= dTdt * dt[ok] * (1 + 1e-6) + 1e-6 * scale)
    # start in gear A with its torque, end locked in gear B with A open
    assert w[0] == pytest.approx(gear_a * w_out[0], rel=1e-9)
    TA0 = (I_out * a_o + c_o * w0 + T_o) / gear_a
    assert TA[0] == pytest.approx(TA0, rel=1e-6)
    assert TB[0] == pytest.approx(0.0, abs=1e-6 * scale)
    hold = np.array(s["phase"]) == "hold in gear B"
    assert hold.sum() >= 2
    assert np.abs(w[hold] - gear_b * w_out[hold]).max() < 1e-6 * w.max()
    assert np.abs(TA[hold]).max() < 1e-6 * scale


def test_friction_upshift_witness_replays_in_the_paper_model():
    v = gearsym.check("dct", "up", speed_kmh=65.0, accel=1.0, method="ocp")
    assert v.feasible is True, v.reason
    replay(v.values["witness"], 65.0, 1.0, i1, i2)
    names = [p["name"] for p in v.values["witness"]["phases"]]
    assert names == ["speed phase", "torque transfer", "inertia phase", "hold in gear B"]
    transfer = v.values["witness"]["phases"][1]
    assert transfer["end_s"] - transfer["start_s"] == pytest.approx(0.2)


def hand_downshift(v_kmh: float, dtd: float, horizon: float = 5.0) -> bool | None:
    """True when this construction makes the dct 2:1 downshift without jerk: the inertia
    phase with T_1 = 0 and T_m = min(T_max, P_max / w_m) (T_2 from Eq:dct2, which must keep
    the sign of clutch 2's slip, w_m > i_2 w_out: T_2 >= 0) until w_m = i_1 w_out; then
    gear 1 must carry the demand after a 0.2 s transfer (T_m <= T_avail at i_1 w_out)."""
    v = v_kmh / 3.6
    w0 = v / r_w
    road = r_w * (0.5 * rho * C_d * A_f * v * v + C_r * m * g)
    # the demand in gear 2: T_m = I_m i2 a_o + c_m i2 w_out + (I_out a_o + c_o w_out + T_o)/i2
    # with T_o = m a r_w + road; solve for a at T_m = dtd * T_avail(i2 w0)
    avail = min(T_max, P_max / (i2 * w0))
    k_a = I_m * i2 / r_w + (I_out / r_w + m * r_w) / i2
    a = (dtd * avail - c_m * i2 * w0 - (c_o * w0 + road) / i2) / k_a
    a_o, T_o = a / r_w, m * a * r_w + road

    def rhs(t, y):
        w_out = w0 + a_o * t
        T2 = (I_out * a_o + c_o * w_out + T_o) / i2
        return [(-c_m * y[0] + min(T_max, P_max / y[0]) - T2) / I_m]

    def sync(t, y):
        return y[0] - i1 * (w0 + a_o * t)

    sync.terminal, sync.direction = True, 1
    sol = solve_ivp(rhs, (0, horizon), [i2 * w0], events=sync, rtol=1e-10, atol=1e-8)
    if not len(sol.t_events[0]):
        return None
    t_end = sol.t_events[0][0] + 0.2
    w_out = w0 + a_o * t_end
    T_m = I_m * i1 * a_o + c_m * i1 * w_out + (I_out * a_o + c_o * w_out + T_o) / i1
    return bool(T_m <= min(T_max, P_max / (i1 * w_out)) and i1 * w_out <= w_max)


def test_a_downshift_without_a_theorem_is_decided_by_the_oracle():
    """dct 2:1 at 105 km/h and -0.4 m/s^2, the one cell of the dct 2:1 accel map
    (5:120:24 km/h, -2:3:26 m/s^2) where no theorem gives a verdict (Theorem 3's premise,
    the off-going clutch only braking, fails): ``method="auto"`` hands it to the oracle,
    which finds no shift. By hand: gear 1 turns the motor at i_1 w_out > w_max, and w_out
    falls at a/r_w, so gear 1 is within the speed limit only after (v - w_max r_w/i_1)/|a|
    = 20.5 s, past the oracle's longest downshift (0.5 s before the transfer, 0.2 s of
    transfer, 5 s of inertia phase, 0.05 s of hold: under 10 s): it cannot end in gear 1."""
    v_kmh, a = 105.0, -0.4
    w0, a_o = v_kmh / 3.6 / r_w, a / r_w
    assert i1 * (w0 + a_o * 10.0) > w_max and i2 * w0 < w_max
    th = gearsym.check("dct", "down", speed_kmh=v_kmh, accel=a)
    assert th.feasible is None and th.theorem == "3", th.reason
    v = gearsym.check("dct", "down", speed_kmh=v_kmh, accel=a, method="auto")
    assert v.values["method"] == "ocp"
    assert v.feasible is False, v.reason
    assert v.values["ocp"]["max_violation"] > 1e-3
    assert v.values["witness"] is None


def test_auto_keeps_the_theorem_where_it_decides():
    v = gearsym.check("dct", "up", speed_kmh=65.0, accel=1.0, method="auto")
    assert v.values["method"] == "theorem"
    assert "witness" not in v.values
    assert v.feasible is gearsym.check("dct", "up", speed_kmh=65.0, accel=1.0).feasible


def test_a_downshift_into_overspeed_has_no_witness():
    # dct 2:1 at 80 km/h: gear 2 turns the motor at i2 w_out, within n_max; gear 1 would turn
    # it at i1 w_out > n_max (and w_out only grows), so no shift can end locked in gear 1
    v_kmh = 80.0
    w0 = v_kmh / 3.6 / r_w
    assert i2 * w0 < w_max < i1 * w0
    v = gearsym.check("dct", "down", speed_kmh=v_kmh, dtd=50.0, method="ocp")
    assert v.feasible is False
    assert v.values["ocp"]["max_violation"] > 1e-3


def test_cli_json_and_text():
    run = [sys.executable, "-m", "gearsym", "check", "dct-owc", "--shift", "up", "--speed",
           "30", "--accel", "1.0", "--method", "ocp"]
    out = subprocess.run([*run, "--format", "json"], capture_output=True, text=True,
                         check=True)
    data = json.loads(out.stdout)
    assert data["method"] == "ocp" and data["feasible"] is True
    assert data["theorem"] == "1" and data["theorem_feasible"] is True
    w = data["witness"]
    assert [p["name"] for p in w["phases"]] == ["torque transfer", "inertia phase",
                                                "hold in gear B"]
    assert len(w["samples"]["t_s"]) == len(w["samples"]["motor_torque_Nm"])
    # Theorem 1's power at the end of the transfer, from the hand formula, is the witness's
    P = theorem1_power(30.0, 1.0)
    k = w["samples"]["phase"].index("inertia phase") - 1
    assert abs(w["samples"]["motor_torque_Nm"][k] * w["samples"]["motor_speed_rad_s"][k]) \
        == pytest.approx(P, rel=1e-6)
    text = subprocess.run(run, capture_output=True, text=True, check=True).stdout
    assert "optimal-control oracle" in text and "Theorem 1 says: feasible" in text
    bad = subprocess.run([*run[:-1], "simplex"], capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_missing_casadi_is_a_clear_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi raises ImportError
    with pytest.raises(gearsym.GearsymError, match=r"gearsym\[ocp\]"):
        gearsym.check("dct", "up", speed_kmh=65.0, accel=1.0, method="ocp")


# ------------------------------------------------------------------ the oracle against the theorems
DOCS = tuple(sorted(str(p) for p in (Path(__file__).resolve().parents[1] / "docs"
                                     / "topologies").glob("*.toml")))
SHIFTS = [(arch, shift) for arch in ("dct", "dct-owc", "dbt", "dbt-owc", *DOCS)
          for shift in ("up", "down")]


def sample(arch: str, shift: str, n: int = 3, seed: int = 16):
    """n cells (speed, demand) of one shift, fixed seed: speeds below 95 % of the speed at
    which the faster-turning gear reaches n_max (typed in: 8000 rpm, r_w = 0.3 m)."""
    from gearsym.numeric.setup import setup

    c = setup(arch, shift, 30.0, dtd_percent=50.0).shift.consts
    r = max(abs(c["r_A"]), abs(c["r_B"]))
    v_lim = w_max * r_w / (r * c["F"]) * 3.6
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(5.0, 0.95 * v_lim)), float(rng.uniform(5.0, 100.0)))
            for _ in range(n)]


# gear 2 of the dct and of the dbt (dbt.toml typed in: sun B2 held; Eq:DBTc1-Eq:DBTc2 give
# w_m = beta1 (1 + beta2) / (beta2 (1 + beta1)) w_out and w_ring = (1 + beta2) / beta2 w_out)
beta1, beta2, I_r, I_F = 2.0, 4.0, 0.03, 7.2
GEAR_2 = {"dct": (i2, I_m * i2 ** 2 + I_out, 1.0),
          "dbt": (beta1 * (1 + beta2) / (beta2 * (1 + beta1)),
                  I_m * (beta1 * (1 + beta2) / (beta2 * (1 + beta1))) ** 2 + I_out
                  + I_r * ((1 + beta2) / beta2) ** 2, I_F)}


def gear_2_margin(arch: str, v_kmh: float, a: float, t: float) -> float:
    """T_avail - T_m (N m) of the motor driving the rigid gear 2 on Definition 1's trajectory
    at time t: the power balance T_m w_m = J w_out a_out + c_m w_m^2 + c_o w_out^2 +
    (T_o / F) w_out, with J the inertia referred to the output shaft."""
    r, J, F = GEAR_2[arch]
    w0, _, T_o = load(v_kmh, a)
    w_out, a_out = (w0 + a / r_w * t) * F, a / r_w * F
    T_m = (J * a_out + c_m * r * r * w_out + c_o * w_out + T_o / F) / r
    return min(T_max, P_max / (r * w_out)) - T_m


def on_coming_brakes(witness: dict) -> bool:
    """Whether the on-coming element carries torque while it slips (in the inertia phase)."""
    smp = witness["samples"]
    return any(abs(T) > 1.0 and abs(sl) > 1e-3 for T, sl, ph in zip(
        smp["T_B_Nm"], smp["slip_B_rad_s"], smp["phase"]) if ph == "inertia phase")


I_s = 0.03


def dbt_speeds(w_m, w_o):
    """(ring, sun) speeds of dbt.toml from Willis' equation of each set, w_s + beta w_r =
    (1 + beta) w_carrier (Eq:DBTc1-Eq:DBTc2; carrier 1 the input, carrier 2 the output)."""
    w_r = ((1 + beta1) * w_m - (1 + beta2) * w_o) / (beta1 - beta2)
    return w_r, (1 + beta1) * w_m - beta1 * w_r


def dbt_accels(w_m, w_o, T_m, T_ring, T_sun, T_o):
    """(w_m', w_o') of dbt.toml with the gear inertias (Eq:DBTEOM1-4 reduced by Lagrange's
    equations on the coordinates (w_m, w_o)): J^T M J q'' = J^T tau, J the shafts' speeds
    (input, output, ring, sun) per coordinate; the brakes' torques act on ring and sun."""
    J = np.array([[1.0, 0.0], [0.0, 1.0], [dbt_speeds(1.0, 0.0)[0], dbt_speeds(0.0, 1.0)[0]],
                  [dbt_speeds(1.0, 0.0)[1], dbt_speeds(0.0, 1.0)[1]]])
    M = np.diag([I_m, I_out, I_r, I_s])
    tau = np.array([T_m - c_m * w_m, -c_o * w_o - T_o / I_F, T_ring, T_sun])
    return np.linalg.solve(J.T @ M @ J, J.T @ tau)


def replay_dbt(witness: dict, v_kmh: float, a: float) -> None:
    """Check a dbt downshift witness (A = brake B2 on the sun, gear 2; B = brake B1 on the
    ring, gear 1) in :func:`dbt_accels`: each brake's slip is its shaft's speed up to a sign
    (found from the witness, which must be +-1 at every slipping node), it carries a torque
    of the sign of its slip (Eq:T1), i.e. -sign * T on its shaft; the output follows
    Definition 1 at every node, the motor speed is Eq:DBTcom1 integrated from the sampled
    torques, the motor within T_max and P_max, and the shift ends locked in gear 1."""
    s = witness["samples"]
    t, Tm, w = (np.array(s[k]) for k in ("t_s", "motor_torque_Nm", "motor_speed_rad_s"))
    TA, TB = np.array(s["T_A_Nm"]), np.array(s["T_B_Nm"])
    w0, _, T_o = load(v_kmh, a)
    w_o = (w0 + a / r_w * t) * I_F
    w_r, w_s = dbt_speeds(w, w_o)
    sign = {}
    for e, shaft in (("A", w_s), ("B", w_r)):
        slip = np.array(s[f"slip_{e}_rad_s"])
        big = np.abs(slip) > 1.0
        ratio = slip[big] / shaft[big]
        assert np.allclose(np.abs(ratio), 1.0, rtol=1e-6), e
        sign[e] = float(np.sign(ratio[0]))
        assert np.all(ratio * sign[e] > 0)
        T = TA if e == "A" else TB
        assert np.all(T[big] * np.sign(slip[big]) >= -1e-6 * T_max), e  # Eq:T1
    acc = np.array([dbt_accels(w[i], w_o[i], Tm[i], -sign["B"] * TB[i], -sign["A"] * TA[i],
                               T_o) for i in range(len(t))])
    assert np.abs(acc[:, 1] - a / r_w * I_F).max() < 1e-4  # Definition 1, rad/s^2

    def rhs_of(sel):
        def rhs(x, y):
            f = [np.interp(x, t[sel], v[sel]) for v in (Tm, TA, TB)]
            w_ox = (w0 + a / r_w * x) * I_F
            return [dbt_accels(y[0], w_ox, f[0], -sign["B"] * f[2], -sign["A"] * f[1],
                               T_o)[0]]
        return rhs
    speed_and_motor(s, rhs_of)
    hold = np.array(s["phase"]) == "hold in gear B"
    assert np.abs(w_r[hold]).max() < 1e-6 * w.max() and np.abs(TA[hold]).max() < 1e-6 * T_max


def classify(arch: str, shift: str, speed: float, dtd: float) -> tuple[str, str]:
    """The class of one cell (docs/certify.md, "The oracle against the theorems") and a line
    that says why: ``agree``; ``no theorem`` (the oracle decides); ``horizon`` (Theorem 3
    synchronises after the oracle's 5 s inertia phase, and the oracle finds the shift with
    a horizon of twice Theorem 3's t_s); ``gear B runs out`` (Theorem 2 ends its shift with
    the transfer, where gear 2 of the typed-in model, or gear B's check for a topology
    without one, still carries the demand, but no shift with the oracle's t_tr transfer and
    hold can end before that margin runs out); ``on-coming brake engaged early`` (Theorem 3,
    which keeps the on-coming element open in the inertia phase, finds none; the oracle's
    witness brakes with it while it slips and replays in the typed-in dbt model:
    :func:`replay_dbt`); ``unexplained`` otherwise. Every witness holds at every node to the
    oracle's TOL."""
    from gearsym.numeric import ocp
    from gearsym.numeric.check import check
    from gearsym.numeric.setup import setup

    s = setup(arch, shift, speed, dtd_percent=dtd)
    sh, sc, veh = s.shift, s.scenario, s.vehicle
    th = check(sh, sc, s.motor, 0.2, veh.dTdt_max)
    r = ocp.solve(sh, sc, s.motor, 0.2, veh.dTdt_max)
    where = f"{Path(arch).stem} {shift} {speed:.2f} km/h {dtd:.2f} %: Theorem {th.theorem}"
    if r.found:
        assert r.max_violation <= ocp.TOL, where
    if th.feasible is None:
        return "no theorem", where
    if th.feasible is r.found:
        return "agree", where
    t_s = th.values.get("sync_time_s")
    if th.feasible and th.theorem == "3" and t_s > ocp.INERTIA_PHASE_MAX:
        longer = ocp.solve(sh, sc, s.motor, 0.2, veh.dTdt_max, max_sync_time=2 * t_s)
        return ("horizon" if longer.found else "unexplained"), f"{where}, t_s = {t_s:.2f} s"
    if th.feasible and th.theorem == "2":
        t_end = th.values["transfer_start_s"] + th.values.get("transfer_duration_s", 0.2)
        earliest = 0.2 + ocp.INERTIA_PHASE_MIN + ocp.HOLD  # no speed phase, shortest rest
        if arch in GEAR_2:
            margin = [gear_2_margin(arch, speed, sc.a, t) for t in (t_end, earliest)]
        else:  # no typed-in model: gear B's check itself (gear_b), at both ends
            from gearsym.numeric.gear_b import gear_B_batch

            margin = [float(gear_B_batch(sh, s.motor, sc.w_out0, sc.a_out, sc.T_o, t)["margin"])
                      for t in (t_end, earliest)]
        if margin[0] >= 0 > margin[1]:
            return "gear B runs out", f"{where}, the theorem's shift ends at {t_end:.3f} s"
    if th.feasible is False and th.theorem == "3" and r.found and arch == "dbt" \
            and on_coming_brakes(r.witness):
        replay_dbt(r.witness, speed, sc.a)
        return "on-coming brake engaged early", where
    return "unexplained", f"{where} says {th.feasible}, the oracle {r.found} ({th.reason})"


def assert_explained(cells) -> None:
    bad = [why for cls, why in cells if cls == "unexplained"]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("arch, shift", SHIFTS)
def test_oracle_and_theorems_agree_on_a_sample_up_to_the_known_classes(arch, shift):
    """Issue 16.2(b) on a fixed sample of two cells a shift (the full run is below)."""
    assert_explained([classify(arch, shift, *cell) for cell in sample(arch, shift, n=2)])


@pytest.mark.full
@pytest.mark.parametrize("arch, shift", SHIFTS)
def test_oracle_and_theorems_agree_on_200_cells_up_to_the_known_classes(arch, shift):
    """Issue 16.2(b): on 200 random cells of every built-in and docs shift (fixed seed) every
    cell is in an agreement class or in a named class of disagreement (:func:`classify`)."""
    assert_explained([classify(arch, shift, *cell) for cell in sample(arch, shift, n=200)])


@pytest.mark.parametrize("arch, shift, speed, dtd, cls", [
    # Theorem 3 synchronises at full torque in 1.24 s and only just catches gear 1's speed
    ("zf8hp", "down", 49.57, 68.01, "agree"),
    # t_s = 4.98 s, just inside the horizon; and t_s = 5.01 s, just beyond it
    ("dbt-owc", "down", 58.43, 19.15, "agree"),
    ("dbt-owc", "down", 42.77, 13.94, "horizon"),
    # Theorem 2's transfer ends after 15 ms, gear 2's margin at T_max runs out at 0.1 s: the
    # verdict now judges gear B after the rate-limited inertia phase (108 ms) and agrees
    ("dbt", "up", 48.24, 68.33, "agree"),
    ("zf8hp", "up", 32.73, 70.58, "gear B runs out"),
    # Theorem 3 with the on-coming brake open finds no synchronisation; with it braking
    # early (the vertex law, docs/theorem3.md) it synchronises after 2.04 s, as the oracle
    ("dbt", "down", 63.28, 56.73, "agree"),
])
def test_the_disagreements_found_on_the_200_cells(arch, shift, speed, dtd, cls):
    """The cells of the full run that first disagreed (docs/certify.md, the classes)."""
    if arch == "zf8hp":
        arch = next(p for p in DOCS if Path(p).stem == arch)
    assert classify(arch, shift, speed, dtd)[0] == cls


@pytest.mark.parametrize("arch, shift, speed, dtd", [
    ("dct", "up", 65.0, 80.0), ("dbt", "down", 40.0, 80.0), ("dct", "down", 40.0, 60.0)])
def test_an_oracle_witness_replays_within_every_tolerance(arch, shift, speed, dtd):
    """The witness at the power limit replays in the forward hybrid simulation within every
    tolerance of docs/certify.md (the motor power between nodes was 2.5e-4 over P_max when
    the limit was met at the nodes only)."""
    from gearsym.numeric import certify
    from gearsym.numeric.setup import setup

    v = gearsym.check(arch, shift, speed_kmh=speed, dtd=dtd, method="ocp")
    assert v.feasible is True, v.reason
    c = certify.certify(setup(arch, shift, speed, dtd_percent=dtd), v.values["witness"])
    assert c["certified"], (c.get("failed"), c.get("reason"))
    # the commanded power within 1e-4 of P_max, by the replay's own figure and by hand:
    # the witness's torque interpolated linearly, times its speed, on a fine grid
    assert c["figures"]["motor_power_use"] <= 1 + 1e-4
    assert peak_interpolated_power(v.values["witness"]["samples"]) <= P_max * (1 + 1e-4)


@pytest.mark.parametrize("speed, dtd", [(42.77, 7.06), (42.77, 81.23), *sample("dct", "down",
                                                                                n=4, seed=5)])
def test_dct_downshift_oracle_matches_the_hand_construction(speed, dtd):
    """dct 2:1: before synchronisation clutch 1 slips backwards (w_m < i_1 w_out), so by
    Eq:T1 T_1 <= 0 and by Eq:dct2 T_2 = (L - i_1 T_1) / i_2; Eq:dct1 then gives
    I_m w_m' = -c_m w_m + T_m - L / i_2 + (i_1 / i_2 - 1) T_1, largest at T_1 = 0 and
    T_m = T_avail(w_m). So :func:`hand_downshift` is the fastest synchronisation there is,
    and the oracle (inertia phase at most 5 s) finds a shift exactly where it syncs within
    5 s and gear 1 then carries the demand, whatever Theorem 3 says."""
    hand = hand_downshift(speed, dtd / 100, horizon=5.0)
    v = gearsym.check("dct", "down", speed_kmh=speed, dtd=dtd, method="ocp")
    assert v.feasible is (hand is True), v.reason


def test_a_slow_synchronisation_is_found_with_a_longer_horizon():
    """dbt-owc 2:1 at 39.43 km/h, 5.14 %: Theorem 3 synchronises after about 12.8 s, beyond
    the oracle's default 5 s inertia phase (docs/certify.md, class 3); with a 20 s horizon
    the oracle finds the shift, and its inertia phase lasts longer than 5 s."""
    kw = dict(speed_kmh=39.43, dtd=5.14, method="ocp")
    assert gearsym.check("dbt-owc", "down", **kw).feasible is False
    v = gearsym.check("dbt-owc", "down", max_sync_time=20.0, **kw)
    assert v.feasible is True, v.reason
    inertia = next(p for p in v.values["witness"]["phases"] if p["name"] == "inertia phase")
    assert inertia["end_s"] - inertia["start_s"] > 5.0


def test_a_scenario_beyond_the_motor_before_the_shift_is_not_started():
    # dct gear 1 at 80 km/h: the motor turns at i1 v / r_w > n_max before the shift starts
    assert i1 * 80.0 / 3.6 / r_w > w_max
    v = gearsym.check("dct", "up", speed_kmh=80.0, dtd=50.0, method="ocp")
    assert v.feasible is False
    assert v.values["ocp"]["status"] == "not started"
    assert "motor speed limit before the shift" in v.reason


def test_trajectory_draws_the_witness(tmp_path):
    """``gearsym trajectory --method ocp`` writes the witness as the theorems' trajectories
    are written: its CSV's power column is T_m w_m within P_max at every node, and a cell
    without a witness is a one-paragraph error."""
    base = [sys.executable, "-m", "gearsym", "trajectory", "dct", "--shift", "up", "--speed",
            "65", "--accel", "1.0", "--method", "ocp"]
    out = subprocess.run([*base, "--out", str(tmp_path)], capture_output=True, text=True,
                         check=True)
    assert (tmp_path / "ocp.png").is_file() and (tmp_path / "ocp.csv").is_file(), out.stdout
    import csv

    rows = list(csv.DictReader((tmp_path / "ocp.csv").open()))
    P = np.array([float(r["P_m_W"]) for r in rows])
    Tw = np.array([float(r["T_m_Nm"]) * float(r["w_in_rad_s"]) for r in rows])
    assert np.allclose(P, Tw) and P.max() <= P_max * (1 + 1e-6)
    bad = subprocess.run([*base[:4], "dct-owc", *base[5:]], capture_output=True, text=True)
    assert bad.returncode == 2 and "found no no-jerk shift" in bad.stderr
    assert "Traceback" not in bad.stderr


@pytest.mark.parametrize("shift, gears", [("up", (i1, i2)), ("down", (i2, i1))])
def test_braking_shifts(shift, gears):
    """Braking at 1.5 m/s^2 from 45 km/h: the wheel load T_o is negative, so Eq:dct2 has
    gear 1's clutch carry T_1 = (I_out a_o + c_o w_out + T_o) / i_1 < 0, which a one-way
    clutch cannot (Eq:torqueOWC): no dct-owc shift into or out of gear 1 exists. The dct's
    friction clutches can: the oracle's witness (the inertia phase first in the braking
    upshift, the torque transfer first in the braking downshift) replays in Eq:dct1-2."""
    w0, a_o, T_o = load(45.0, -1.5)
    assert (I_out * a_o + c_o * w0 + T_o) / i1 < 0
    assert gearsym.check("dct-owc", shift, speed_kmh=45.0, accel=-1.5,
                         method="ocp").feasible is False
    v = gearsym.check("dct", shift, speed_kmh=45.0, accel=-1.5, method="ocp")
    assert v.feasible is True, v.reason
    replay(v.values["witness"], 45.0, -1.5, *gears)
    first = "inertia phase" if shift == "up" else "torque transfer"
    names = [p["name"] for p in v.values["witness"]["phases"]]
    assert names.index(first) == 1


# ------------------------------------------------------------------ braking and decelerating cells
def brake_sample(arch: str, shift: str, n: int = 3, seed: int = 17):
    """n cells (speed, kind, value) of one shift, fixed seed, speeds as :func:`sample` bounds
    them, the demand in turn a braking DTD (``"dtd"``, -100..-5 %), a deceleration
    (``"accel"``, -3..0 m/s^2: braking but where it is light) and a light deceleration
    (``"accel"``, -0.5..0 m/s^2: power-on where the road load is larger, so Theorems 1-3
    with a < 0)."""
    speeds = [v for v, _ in sample(arch, shift, n, seed)]
    rng = np.random.default_rng(seed + 1)
    ranges = (("dtd", -100.0, -5.0), ("accel", -3.0, 0.0), ("accel", -0.5, 0.0))
    return [(v, ranges[k % 3][0], float(rng.uniform(*ranges[k % 3][1:])))
            for k, v in enumerate(speeds)]


def hold_sample(arch: str, n: int = 2, seed: int = 18):
    """n downshift cells (speed, "accel", a) where gear B (the faster-turning gear) starts
    beyond n_max and gear A within it (typed in: 8000 rpm, r_w = 0.3 m), decelerating at
    -3..0 m/s^2: the motor reaches its speed limit and must wait there until the vehicle has
    slowed to gear B's speed (Theorem 3's and the braking downshift's wait)."""
    from gearsym.numeric.setup import setup

    c = setup(arch, "down", 30.0, dtd_percent=50.0).shift.consts
    v_B, v_A = (w_max * r_w / (abs(c[k]) * c["F"]) * 3.6 for k in ("r_B", "r_A"))
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(1.02 * v_B, 0.98 * v_A)), "accel", float(rng.uniform(-3.0, 0.0)))
            for _ in range(n)]


def short_hold_finds(sh, sc, motor, dTdt_max: float) -> bool:
    """Whether the oracle finds the shift when its hold in gear B lasts 1 ms (not 50 ms) on
    a twice finer grid."""
    from gearsym.numeric import ocp

    hold = ocp.HOLD
    try:
        ocp.HOLD = 1e-3
        return ocp.solve(sh, sc, motor, 0.2, dTdt_max, refine=2).found
    finally:
        ocp.HOLD = hold


def classify_braking(arch: str, shift: str, speed: float, kind: str, value: float):
    """The class of one braking or decelerating cell (docs/certify.md, "Braking and
    decelerating cells") and a line that says why: :func:`classify`'s at the cell's DTD, or
    where that leaves a braking shift (``theorem`` ``"regen"``) unexplained, ``horizon`` (the
    braking downshift synchronises, after its wait at n_max, more than the oracle's 5 s
    inertia phase after the transfer, and the oracle finds it with twice the theorem's t_s)
    or ``gear B runs out in the hold`` (the braking upshift: gear B carries the demand at
    the end of the theorem's shift but no longer 50 ms later, at the end of the oracle's hold
    in gear B, and the oracle finds the shift with a 1 ms hold)."""
    from gearsym.numeric import ocp
    from gearsym.numeric.check import check
    from gearsym.numeric.gear_b import gear_B_batch
    from gearsym.numeric.setup import setup

    s = setup(arch, shift, speed, **{"dtd_percent" if kind == "dtd" else kind: value})
    sh, sc, veh = s.shift, s.scenario, s.vehicle
    cls, why = classify(arch, shift, speed, 100 * sc.dtd)
    why = f"{why} ({kind} {value:.3f})"
    th = check(sh, sc, s.motor, 0.2, veh.dTdt_max)
    if cls != "unexplained" or th.theorem != "regen" or not th.feasible:
        return cls, why
    t_s = th.values.get("sync_time_s")
    if t_s is not None and t_s - 0.2 > ocp.INERTIA_PHASE_MAX:
        longer = ocp.solve(sh, sc, s.motor, 0.2, veh.dTdt_max, max_sync_time=2 * t_s)
        return ("horizon" if longer.found else "unexplained"), f"{why}, t_s = {t_s:.2f} s"
    if "shift_end_s" in th.values:
        t_end = th.values["shift_end_s"]
        margin = [float(gear_B_batch(sh, s.motor, sc.w_out0, sc.a_out, sc.T_o, t)["margin"])
                  for t in (t_end, t_end + ocp.HOLD)]
        if margin[0] >= 0 > margin[1] and short_hold_finds(sh, sc, s.motor, veh.dTdt_max):
            return "gear B runs out in the hold", f"{why}, margin {margin[0]:.3f} N m"
    return cls, why


@pytest.mark.parametrize("arch, shift", SHIFTS)
def test_oracle_and_theorems_agree_on_braking_cells_up_to_the_known_classes(arch, shift):
    """Braking and decelerating cells, a fixed sample of three a shift and one speed-limit
    wait a downshift (the whole comparison is below)."""
    cells = brake_sample(arch, shift) + (hold_sample(arch, 1) if shift == "down" else [])
    assert_explained([classify_braking(arch, shift, *cell) for cell in cells])


@pytest.mark.full
@pytest.mark.parametrize("arch, shift", SHIFTS)
def test_oracle_and_theorems_agree_on_60_braking_cells_up_to_the_known_classes(arch, shift):
    """On 60 braking or decelerating cells of every built-in and docs shift (20 DTDs in
    -100..-5 %, 20 decelerations in -3..0 m/s^2, 20 in -0.5..0 m/s^2), and on 20 downshift
    cells that wait at the motor's speed limit, every cell is in an agreement class or a
    named class of disagreement (:func:`classify_braking`)."""
    cells = brake_sample(arch, shift, 60) + (hold_sample(arch, 20) if shift == "down" else [])
    assert_explained([classify_braking(arch, shift, *cell) for cell in cells])


def test_a_braking_upshift_whose_gear_b_runs_out_in_the_oracles_hold():
    """simpson 1:2 at 71.47 km/h, DTD -87.276 %: the braking verdict judges gear 2 at the end
    of its shift (0.45 s) with 0.036 N m to spare. Braking, the slowing vehicle needs ever
    more motor torque in gear 2 (its damping's share falls) and the motor is at T_max, so the
    margin runs out about 30 ms later, before the end of the oracle's 50 ms hold in gear B.
    With a 1 ms hold the oracle finds the shift: the limit is the oracle's hold."""
    simpson = next(p for p in DOCS if Path(p).stem == "simpson")
    assert classify_braking(simpson, "up", 71.47, "dtd", -87.276)[0] == \
        "gear B runs out in the hold"


@pytest.mark.parametrize("a, theorem", [(-1.0, "regen"), (-0.2, "3")])
def test_a_downshift_waits_at_the_speed_limit_beyond_the_horizon(a, theorem):
    """dct 2:1 from 110 km/h, braking at 1.0 m/s^2 (the braking downshift) or coasting at
    0.2 m/s^2 with the motor still driving (the road load is larger: Theorem 3). Gear 1
    would turn the motor at i_1 v / r_w > n_max, so the motor waits at n_max (a clutch
    slipping) until the vehicle has slowed to v_1 = w_max r_w / i_1 (typed in), at
    (v - v_1) / |a| (8.6 s, 48.1 s): the verdict's synchronisation. The oracle's 5 s inertia
    phase cannot reach it; with twice that horizon it finds the shift, gear 1 locked no
    earlier."""
    v = 110.0
    w0, a_o, T_o = load(v, a)
    assert (I_out * a_o + c_o * w0 + T_o > 0) is (theorem == "3")  # gear 2 drives or brakes
    t_hand = (v / 3.6 - w_max * r_w / i1) / -a
    th = gearsym.check("dct", "down", speed_kmh=v, accel=a)
    assert th.theorem == theorem and th.feasible is True, th.reason
    assert th.values["sync_time_s"] == pytest.approx(t_hand, abs=1e-3)
    assert gearsym.check("dct", "down", speed_kmh=v, accel=a, method="ocp").feasible is False
    o = gearsym.check("dct", "down", speed_kmh=v, accel=a, method="ocp",
                      max_sync_time=2 * t_hand)
    assert o.feasible is True, o.reason
    locked = next(p for p in o.values["witness"]["phases"] if p["name"] == "inertia phase")
    assert locked["end_s"] >= t_hand - 1e-6


def test_a_witness_at_the_iteration_limit_is_a_witness():
    """zf8hp 2:1 braking at 1.442 m/s^2 from 75.54 km/h (the motor waits at n_max from
    0.4 s): IPOPT stops at its iteration limit at a point within 1e-9 of every constraint.
    The oracle took only a converged point for a witness and so found none; the point is a
    no-jerk shift (the forward replay certifies it), and now the oracle's witness."""
    from gearsym.numeric import certify
    from gearsym.numeric.setup import setup

    zf8hp = next(p for p in DOCS if Path(p).stem == "zf8hp")
    v = gearsym.check(zf8hp, "down", speed_kmh=75.54, accel=-1.442, method="ocp")
    assert v.feasible is True and v.values["theorem_feasible"] is True, v.reason
    assert v.values["ocp"]["max_violation"] <= 1e-6
    c = certify.certify(setup(zf8hp, "down", 75.54, accel=-1.442), v.values["witness"])
    assert c["certified"], (c.get("failed"), c.get("reason"))
