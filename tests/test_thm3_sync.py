"""Theorem 3's inertia phase where the held-torque law synchronises in a way the first
integration missed (issue 16, "every verdict true"): a near-tangent synchronisation (the
input touches gear-B speed and falls back inside one step) on random topology 0 at m1 = 2.8,
and a negative decay rate k (the closed form's k >= 0 does not hold) on random topology 7.

The reference is the reduced input equation typed in here from the C-form (docs/theorems.md)
with each shift's constants written out by hand: the on-coming element open (T_B = 0), the
output on its no-jerk trajectory, so T_A = (I_out a_out - C5 X - C6 Y)/C7, and the motor at
T_avail(w) = min(T_max, P_max/w) lowered to the torque that zeroes T_A where T_A would
oppose the slip; integrated by SciPy's solve_ivp until gear-B speed.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _c_harness import CC, compile_harness, run_harness
from scipy.integrate import solve_ivp
from test_c_boundary import MODULES, NO_VERDICT, Case, harness_source
from topogen import generate

import gearsym
from gearsym.numeric.loader import load_module
from gearsym.numeric.setup import setup
from gearsym.numeric.theorem3 import theorem3_batch
from gearsym.units import KMH

P_MAX, T_MAX, W_MAX = 200e3, 450.0, 8000 * np.pi / 30  # the paper's example motor

#: Random topology 0, shift 1:2 at m1 = 2.8 (a downshift: the brake E3 off, the one-way
#: clutch E6 on), and random topology 7's 2:1: their C-form constants.
CFORM = {
    0: dict(C1=0.39195965984279574, C2=-0.21266078688599935, C3=0.9874098631235938,
            C5=-0.21266078688599935, C6=0.29305305736927345, C7=-1.0332093475199646,
            I_in=0.1, I_out=0.1, d11=0.01, d12=0.0, d21=0.0, d22=0.1668, F=8.0,
            r_A=2.8, r_B=3.0, k_A=-1.0),
    7: dict(C1=0.7778834318005604, C2=1.034367744268037, C3=0.6964290565745944,
            C5=0.06895784961786913, C6=0.5929081304601942, C7=-0.09743845885379548,
            I_in=0.3, I_out=0.02, d11=0.052378386297933476, d12=-0.02179237495577846,
            d21=-0.02179237495577846, d22=0.05120636361362345, F=5.5,
            r_A=0.24103299856527977, r_B=1.0, k_A=-1.3175803402646502),
}


def decay_rate(c: dict) -> float:
    """k: minus d(w_in')/d(w_in) of the reduced input equation (T_A eliminated)."""
    g1, g2 = c["C1"] - c["C3"] * c["C5"] / c["C7"], c["C2"] - c["C3"] * c["C6"] / c["C7"]
    return (g1 * c["d11"] + g2 * c["d21"]) / c["I_in"]


def reference_sync(c: dict, w_out0: float, a_out: float, T_o: float) -> float | None:
    """t_s of the inertia phase under the held-torque law, by solve_ivp (None: never)."""
    def torques(t, w):
        w_out = w_out0 + a_out * t
        Y = -T_o / c["F"] - c["d21"] * w - c["d22"] * w_out
        X = min(T_MAX, P_MAX / w) - c["d11"] * w - c["d12"] * w_out
        T_A = (c["I_out"] * a_out - c["C5"] * X - c["C6"] * Y) / c["C7"]
        if np.sign(c["k_A"]) * T_A < 0:  # hold T_A at zero, never above T_avail
            X = min(X, (c["I_out"] * a_out - c["C6"] * Y) / c["C5"])
            T_A = (c["I_out"] * a_out - c["C5"] * X - c["C6"] * Y) / c["C7"]
        return X, Y, T_A

    def rhs(t, y):
        X, Y, T_A = torques(t, y[0])
        return [(c["C1"] * X + c["C2"] * Y + c["C3"] * T_A) / c["I_in"]]

    def sync(t, y):
        return y[0] - c["r_B"] * (w_out0 + a_out * t)
    sync.terminal, sync.direction = True, 1
    sol = solve_ivp(rhs, (0.0, 60.0), [c["r_A"] * w_out0], events=[sync], rtol=1e-11,
                    atol=1e-10, max_step=2e-3)
    assert a_out >= 0 or sol.y[0].max() < W_MAX * (1 - 1e-6)  # no hold at n_max here
    return float(sol.t_events[0][0]) if len(sol.t_events[0]) else None


@pytest.fixture(scope="module")
def derived(tmp_path_factory):
    """Random topologies 0 and 7 derived by ``gearsym derive``: {seed: (folder, module)};
    every one-way element made a friction one (the same C-forms: the synchronisation is
    what is tested). Of no gear (0's E2, 7's E4) they would lock these shifts first
    (docs/certify.md, item 20); off-going (0's E6, 7's E7) Theorem 3's construction would
    need them to carry torque while slipping (no verdict)."""
    out = {}
    for seed in (0, 7):
        tmp = tmp_path_factory.mktemp(f"random{seed}")
        text = generate(seed).text
        (tmp / "t.toml").write_text(text.replace('"one-way-clutch"', '"clutch"')
                                    .replace('"one-way-brake"', '"brake"'))
        r = subprocess.run([sys.executable, "-m", "gearsym", "derive", str(tmp / "t.toml"),
                            "--out", str(tmp / "out")], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        out[seed] = (str(tmp / "out"), load_module(str(tmp / "out")))
    return out


@pytest.fixture(scope="module")
def c_harness(derived, tmp_path_factory):
    if CC is None:
        pytest.skip("no C compiler (cc/gcc) on this machine")
    mods = {f"random_{s}": m for s, (_, m) in derived.items()}
    extra = tuple(Path(f) / "c" / f"random_{s}.c" for s, (f, _) in derived.items())
    return compile_harness(harness_source({**MODULES, **mods}),
                           tmp_path_factory.mktemp("c_thm3"), extra=extra)


#: (seed, shift, params, km/h, demands in %): the near-tangent band (before: "never
#: synchronises" from 77.671 %), its neighbours either side; k < 0 cells of the coarse map.
CELLS = [(0, "1:2", {"m1": 2.8}, 27.0, (77.665, 77.671, 77.675, 77.679, 77.681)),
         (7, "2:1", {}, 10.0, (20.0, 60.0)), (7, "2:1", {}, 30.0, (10.0, 50.0, 100.0)),
         (7, "2:1", {}, 90.0, (40.0, 100.0))]


def test_the_reference_model_is_the_shifts_cform(derived):
    """The typed-in constants are the derived shifts' (so the reference is that shift), and
    random topology 7's decay rate is negative: -0.161 1/s."""
    for seed, shift, params, *_ in CELLS[:2]:
        sh = setup(derived[seed][0], shift, 30.0, accel=0.0, params=params).shift
        for k, v in CFORM[seed].items():
            assert float(sh.consts[k]) == pytest.approx(v, rel=1e-12), (seed, k)
    assert decay_rate(CFORM[7]) == pytest.approx(-0.16110592, abs=1e-7)
    assert decay_rate(CFORM[0]) > 0


@pytest.mark.parametrize(("seed", "shift", "params", "kmh", "demands"), CELLS)
def test_sync_time_check_map_and_c_agree_with_the_reference(derived, c_harness, seed, shift,
                                                             params, kmh, demands):
    """theorem3_batch's t_s equals the reference's, check's and the map's verdict is
    "feasible" exactly where the reference synchronises (below n_max), and the C verdict
    is Python's on every cell."""
    folder, mod = derived[seed]
    m = gearsym.map(folder, shift, speed_kmh=[kmh], dtd=list(demands), boundary=False,
                    figures=False, params=params or None)
    case = Case(folder, shift, params, stem=f"random_{seed}", mod=mod)
    requests = []
    for j, d in enumerate(demands):
        s = setup(folder, shift, kmh, dtd_percent=d, params=params)
        sc = s.scenario
        want = reference_sync(CFORM[seed], sc.w_out0, sc.a_out, sc.T_o)
        got = theorem3_batch(s.shift, s.motor, [sc.w_out0], [sc.a_out], [sc.T_o])
        if want is None:
            assert np.isnan(got["t_s"][0]), (d, got["t_s"])
        else:
            assert got["t_s"][0] == pytest.approx(want, abs=1e-5), d
        feasible = want is not None and CFORM[seed]["r_B"] * (
            sc.w_out0 + sc.a_out * want) <= W_MAX
        v = gearsym.check(folder, shift, speed_kmh=kmh, dtd=d, params=params or None)
        assert v.feasible is feasible, (d, v.reason)
        assert m.feasible[0, j] == float(feasible), d
        requests.append(case.request("S", kmh * KMH, sc.a, 0.0))
    c = [int(r[0]) for r in run_harness(c_harness, requests)]
    want_c = [NO_VERDICT if np.isnan(x) else int(x) for x in m.feasible[0]]
    assert c == want_c


def test_a_witness_under_max_sync_time_synchronises_within_it():
    """dbt 2:1 at 30 km/h, 0 m/s^2: the held-torque law synchronises after about 5 s, the
    vertex law (the on-coming element braking early) in about 0.33 s; with
    --max-sync-time 4.5 the verdict is the vertex law's, and so must be its witness: its
    on-coming element sticks (its slip, motor speed minus gear-B speed, zero) before 4.5 s."""
    v = gearsym.check("dbt", "2:1", speed_kmh=30.0, accel=0.0, max_sync_time=4.5)
    assert v.feasible is True
    w = v.witness
    s = w["samples"]
    stuck = [p["start_s"] for p in w["phases"] if p["modes"]["B"] == "stuck"]
    assert stuck and stuck[0] <= 4.5
    i = int(np.searchsorted(s["t_s"], stuck[0]))
    assert abs(s["slip_B_rad_s"][i]) <= 1e-6 * s["motor_speed_rad_s"][i]
