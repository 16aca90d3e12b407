"""Both gears carry the demand, and no shift between reverse and a forward gear in motion.

The oracle is written here from the paper's equations, not from gearsym's code: the speeds of
every shaft in a gear from the topology file's kinematic constraints (Eq:Plspeed for each
planetary set, a mesh's ratio, an engaged clutch's equal speeds, a brake's zero), and the motor
torque gear B needs from the power balance of Eq:gen11-Eq:gen12 with every shaft on the
no-jerk trajectory of Definition 1 (the engaged elements do no work):

    T_m r w_out = sum_k I_k rho_k^2 w_out a_out + sum_k c_k rho_k^2 w_out^2 + (T_o / F) w_out

with rho_k the speed of shaft k per output-shaft speed and r = rho_input. Every feasible cell
of a map must have that torque within min(T_max, P_max / w) and the speed within n_max at the
end of the shift's construction, in gear A at the start and in gear B at the end.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym.numeric.loader import load_module

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

DOCS = Path(__file__).resolve().parents[1] / "docs" / "topologies"
VEHICLE = {"m": 6500.0, "r_w": 0.3, "A_f": 6.0, "C_d": 0.7, "C_r": 0.007, "rho": 1.2,
           "g": 9.81, "alpha": 0.0}
MOTOR = {"P_max": 200e3, "T_max": 450.0, "w_max": 8000 * 2 * math.pi / 60}
SHIFTS = [("dct", "1:2"), ("dct", "2:1"), ("dct-owc", "1:2"), ("dct-owc", "2:1"),
          ("dbt", "1:2"), ("dbt", "2:1"), ("dbt-owc", "1:2"), ("dbt-owc", "2:1"),
          (str(DOCS / "simpson.toml"), "1:2"), (str(DOCS / "simpson.toml"), "3:2"),
          (str(DOCS / "ravigneaux.toml"), "2:3"), (str(DOCS / "ravigneaux.toml"), "4:3")]


def topology(arch: str) -> dict:
    if arch.endswith(".toml"):
        return tomllib.loads(Path(arch).read_text())
    return tomllib.loads(resources.files("gearsym.builtin").joinpath(f"{arch}.toml").read_text())


def shaft_speeds(topo: dict, gear: str) -> dict[str, float]:
    """Every shaft's speed per output-shaft speed in ``gear``, from the constraints alone."""
    p = topo["parameters"]
    names = list(topo["shafts"])
    col = {n: i for i, n in enumerate(names)}
    rows, rhs = [], []

    def row(coeffs: dict[str, float], b: float = 0.0) -> None:
        r = np.zeros(len(names))
        for n, c in coeffs.items():
            r[col[n]] += c
        rows.append(r)
        rhs.append(b)

    for ps in topo.get("planetary", []):
        beta = (p[ps["ratio"]] if "ratio" in ps
                else ps["teeth"]["ring"] / ps["teeth"]["sun"])
        if ps.get("type") == "double-pinion":  # (w_s - w_c) = beta (w_r - w_c)
            row({ps["sun"]: 1.0, ps["ring"]: -beta, ps["carrier"]: beta - 1})
        else:  # Eq:Plspeed: N_s w_s + N_r w_r = (N_s + N_r) w_c
            row({ps["sun"]: 1.0, ps["ring"]: beta, ps["carrier"]: -(1 + beta)})
    for mesh in topo.get("mesh", []):
        ratio = mesh["ratio"]
        row({mesh["a"]: 1.0, mesh["b"]: -(p[ratio] if isinstance(ratio, str) else ratio)})
    for name in topo["gears"][gear]:
        el = topo["elements"][name]
        if "shaft" in el:
            row({el["shaft"]: 1.0})
        else:
            row({el["a"]: 1.0, el["b"]: -1.0})
    out = next(n for n, s in topo["shafts"].items() if s.get("role") == "output")
    row({out: 1.0}, 1.0)
    x, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    assert np.allclose(np.array(rows) @ x, rhs)
    return dict(zip(names, x))


def motor_in_gear(topo: dict, gear: str, v0, a, t) -> tuple[np.ndarray, np.ndarray]:
    """(motor torque, motor speed) that ``gear`` needs at time t of the no-jerk trajectory
    started at v0 (m/s) with acceleration a (m/s^2): the power balance above."""
    p = topo["parameters"]
    fd = topo.get("final_drive", 1.0)
    F = p[fd] if isinstance(fd, str) else float(fd)
    rho = shaft_speeds(topo, gear)
    r = rho[next(n for n, s in topo["shafts"].items() if s.get("role") == "input")]
    inertia = sum(p[s["inertia"]] * rho[n] ** 2 for n, s in topo["shafts"].items()
                  if "inertia" in s)
    damping = sum(p[s["damping"]] * rho[n] ** 2 for n, s in topo["shafts"].items()
                  if "damping" in s)
    veh = VEHICLE
    T_v = veh["r_w"] * (0.5 * veh["rho"] * veh["A_f"] * veh["C_d"] * v0 ** 2
                        + veh["m"] * veh["g"] * veh["C_r"])  # Eq:forces, held at v0
    T_o = veh["m"] * veh["r_w"] * a + T_v  # Definition 1
    w_out = F * (v0 + a * t) / veh["r_w"]
    a_out = F * a / veh["r_w"]
    T_m = (inertia * a_out + damping * w_out + T_o / F) / r
    return T_m, r * w_out


def within(T_m, w) -> np.ndarray:
    avail = np.minimum(MOTOR["T_max"], MOTOR["P_max"] / np.maximum(w, 1e-300))
    return (np.abs(T_m) <= avail * (1 + 1e-6) + 1e-6) & (w <= MOTOR["w_max"] * (1 + 1e-9))


@pytest.mark.parametrize("axis", ["accel", "dtd"])
@pytest.mark.parametrize("arch,shift", SHIFTS, ids=[f"{Path(a).stem}-{s}" for a, s in SHIFTS])
def test_feasible_cells_carry_the_demand_in_both_gears(arch, shift, axis):
    """Every feasible cell: gear A carries the scenario at the start and gear B at the end of
    the construction (the map's shift_end_s; the braking shift at its start speed)."""
    topo = topology(arch)
    kw = {"accel": "-2:3:21"} if axis == "accel" else {"dtd": "0:100:21"}
    m = gearsym.map(arch, shift, speed_kmh="5:120:24", boundary=False, **kw)
    a_gear, b_gear = shift.split(":")
    v0 = np.repeat(m.speed_kmh / 3.6, len(m.values)).reshape(m.feasible.shape)
    a = m["accel_mps2"]
    ok = m.feasible == 1.0
    regen = m["theorem"] == "regen"
    # the braking downshift ends at its synchronisation (its own construction, "Scenario 3"),
    # other braking shifts are judged at the start speed
    sync = m["sync_time_s"]
    t_end = np.where(regen, np.where(np.isfinite(sync), sync, 0.0), m["shift_end_s"])
    assert np.isfinite(t_end[ok]).all(), "a feasible cell without the end of its shift"
    assert (t_end[ok & ~regen] > 0).all()
    T_A, w_A = motor_in_gear(topo, a_gear, v0, a, 0.0)
    T_B, w_B = motor_in_gear(topo, b_gear, v0, a, np.nan_to_num(t_end))
    assert within(T_A, w_A)[ok].all()
    bad = ok & ~within(T_B, w_B)
    assert not bad.any(), (f"{bad.sum()} feasible cells where gear {b_gear} cannot carry the "
                           f"demand, e.g. {v0[bad][0] * 3.6:.1f} km/h, {a[bad][0]:.3f} m/s^2")
    # Not vacuous: where gear B fails already at the start while the output speeds up and
    # the motor drives, the cell is not feasible, and gear B is named where gear A carries.
    T_B0, w_B0 = motor_in_gear(topo, b_gear, v0, a, 0.0)
    never = ~within(T_B0, w_B0) & (a >= 0) & (T_B0 > 0) & within(T_A, w_A) & ~regen
    assert not (ok & never).any()
    named = m["binding"] == "gear B cannot carry the demand"
    assert (m.feasible[named] == 0.0).all()


def test_the_issue_example_names_gear_2():
    """dct 1:2 at 20 km/h, 2 m/s^2: about 692 N m in gear 2 against 450 (the issue)."""
    topo = topology("dct")
    T_B, w_B = motor_in_gear(topo, "2", 20 / 3.6, 2.0, 0.0)
    assert T_B > MOTOR["T_max"]
    v = gearsym.check("dct", "1:2", speed_kmh=20, accel=2.0).to_dict()
    assert v["feasible"] is False
    assert "gear 2 cannot carry the demand" in v["reason"]
    g = v["gear_B"]
    want, _ = motor_in_gear(topo, "2", 20 / 3.6, 2.0, g["shift_end_s"])
    assert g["motor_torque_required_Nm"] == pytest.approx(want, rel=1e-9)
    assert g["motor_torque_available_Nm"] == pytest.approx(MOTOR["T_max"])


def test_check_and_map_agree_on_gear_B():
    """The map's cells are check's verdicts where gear B decides (one logic)."""
    m = gearsym.map("dct", "1:2", speed_kmh="10:60:6", accel="0.5:3:6", boundary=False)
    named = np.argwhere(m["binding"] == "gear B cannot carry the demand")
    assert len(named)
    for i, j in named:
        v = gearsym.check("dct", "1:2", speed_kmh=float(m.speed_kmh[i]),
                          accel=float(m.values[j])).to_dict()
        assert v["feasible"] is False and "cannot carry the demand" in v["reason"]


def _gearsym(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gearsym.cli", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("shift", ["R:1", "1:R"])
def test_reverse_to_forward_is_refused(shift):
    """A shift between reverse and a forward gear reverses the motor: exit 2, one paragraph,
    naming the shift; the ratios' signs from the kinematics written here."""
    topo = topology(str(DOCS / "simpson.toml"))
    r_R = shaft_speeds(topo, "R")["input"]
    r_1 = shaft_speeds(topo, "1")["input"]
    assert r_R * r_1 < 0
    p = _gearsym("check", str(DOCS / "simpson.toml"), "--shift", shift, "--speed", "10",
                 "--accel", "0.5")
    assert p.returncode == 2 and not p.stdout
    assert f"--shift {shift}" in p.stderr and "Traceback" not in p.stderr
    assert "in motion" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_shift_all_leaves_out_reverse():
    """``--shift all`` maps every shift in motion: those between gears whose input turns the
    same way (signs from the kinematics written here)."""
    path = str(DOCS / "simpson.toml")
    topo = topology(path)
    r = {g: shaft_speeds(topo, g)["input"] for g in topo["gears"]}
    p = _gearsym("map", path, "--shift", "all", "--speed", "20:40:2", "--accel", "0:1:2",
                 "--format", "json")
    assert p.returncode == 0, p.stderr
    got = {entry["shift"] for entry in json.loads(p.stdout)["maps"]}
    want = {s for s in load_module(path).SHIFTS if r[s.split(":")[0]] * r[s.split(":")[1]] > 0}
    assert got == want and not any("R" in s for s in got)


def test_up_and_down_follow_the_ratio_in_the_direction_of_travel():
    """An upshift lowers |ratio|: simpson 2:3 up, 3:2 down (ratios from the kinematics)."""
    path = str(DOCS / "simpson.toml")
    topo = topology(path)
    r = {g: abs(shaft_speeds(topo, g)["input"]) for g in ("2", "3")}
    for shift, up in (("2:3", r["2"] > r["3"]), ("3:2", r["3"] > r["2"])):
        p = _gearsym("check", path, "--shift", shift, "--speed", "40", "--accel", "0.3")
        assert p.returncode == 0, p.stderr
        assert ("(upshift)" if up else "(downshift)") in p.stdout.splitlines()[0]
