"""One-way elements a shift engages in neither gear (issue 16): check, map, boundary and C.

Two hand-built three-speed Simpson gearsets (docs/topologies/simpson.toml with a one-way
brake added). ``f1``: a one-way brake F1 on the sun makes second gear (gears 1 = CF + BLR,
2 = CF + F1, 3 = CF + CR). In first gear the rear carrier is held, so the sun turns
backwards and F1 would slip forward (slip = -w_sun > 0 cannot occur, Eq:torqueOWC): the
shifts 1:3 and 3:1, which engage F1 in neither gear, cannot be made. ``f2``: the classic
one-way brake F2 on the rear carrier makes first gear (1 = CF + F2, 2 = CF + B2, 3 = CF +
CR); in the 2:3 and 3:2 it overruns in both gears as the vehicle moves forward (the control:
every verdict is the friction Simpson's) and locks at standstill as the output turns
backwards. The slips are solved by hand from Willis's equations (test_certify.gear_speeds),
never from gearsym's derivation.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib
from _c_harness import CC, compile_harness, run_harness
from test_c_boundary import MODULES, Case, harness_source
from test_certify import one_way_slip

import gearsym
from gearsym.units import KMH

ROOT = Path(__file__).resolve().parent.parent
IDLE = "one-way element of neither gear locks"
SPEEDS, ACCELS = "0:60:4", "-1.5:1.5:5"  # standstill, both directions of the output
FORWARD, BACKWARD = 4, 8  # GEARSYM_IDLE_ONE_WAY_LOCKS_*
BLOCKED_IDLE = 5  # GEARSYM_BLOCKED_IDLE_ONE_WAY_LOCKS
BAD_INPUT = -3  # GEARSYM_BAD_INPUT


def simpson(variant: str) -> str:
    """The Simpson file with a one-way brake: ``f1`` on the sun for gear 2, ``f2`` on the
    rear carrier for gear 1."""
    text = (ROOT / "docs" / "topologies" / "simpson.toml").read_text()
    text = text.replace('name = "simpson"', f'name = "simpson_{variant}"')
    if variant == "f1":
        text = text.replace('B2 = { kind = "brake", shaft = "sun" }',
                            'B2 = { kind = "brake", shaft = "sun" }\n'
                            'F1 = { kind = "one-way-brake", shaft = "sun" }')
        return text.replace('2 = ["CF", "B2"]', '2 = ["CF", "F1"]')
    text = text.replace('BLR = { kind = "brake", shaft = "rear_carrier" }',
                        'BLR = { kind = "brake", shaft = "rear_carrier" }\n'
                        'F2 = { kind = "one-way-brake", shaft = "rear_carrier" }')
    return text.replace('1 = ["CF", "BLR"]', '1 = ["CF", "F2"]')


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """{variant: (file, its data read with tomllib)}, the friction Simpson as ``plain``."""
    tmp = tmp_path_factory.mktemp("idle_one_way")
    out = {}
    for variant in ("f1", "f2"):
        p = tmp / f"simpson_{variant}.toml"
        p.write_text(simpson(variant))
        out[variant] = (str(p), tomllib.loads(p.read_text()))
    plain = ROOT / "docs" / "topologies" / "simpson.toml"
    out["plain"] = (str(plain), tomllib.loads(plain.read_text()))
    return out


def hand_locks(topo: dict, shift: str, element: str, speed: np.ndarray, accel: np.ndarray):
    """Where ``element`` would lock in the shift: its slip by hand in gear A or gear B (per
    unit output speed) times the output's direction (v's, at standstill a's) > 0."""
    direction = np.where(speed > 0, 1.0, np.sign(accel))
    return np.logical_or.reduce([one_way_slip(topo, element, g) * direction > 1e-12
                                 for g in shift.split(":")])


def grid(m) -> tuple[np.ndarray, np.ndarray]:
    return np.meshgrid(m.speed_kmh, m.values, indexing="ij")


@pytest.mark.parametrize("shift", ["1:3", "3:1"])
def test_a_one_way_element_of_neither_gear_that_locks_blocks_the_shift(files, shift):
    """f1: F1 slips forward in gear 1 and back in gear 3 (by hand); the 1:3 and 3:1 are
    blocked wherever the output turns (every cell but standstill with a = 0), in the map
    and in check, which names F1; before (the friction Simpson, same C-form) most of them
    were feasible or decided by a theorem."""
    path, topo = files["f1"]
    assert one_way_slip(topo, "F1", "1") > 0 > one_way_slip(topo, "F1", "3")
    m = gearsym.map(path, shift, speed_kmh=SPEEDS, accel=ACCELS, boundary=False,
                    figures=False)
    k, a = grid(m)
    want = hand_locks(topo, shift, "F1", k, a)
    np.testing.assert_array_equal(m["binding"] == IDLE, want)
    assert np.all(m.feasible[want] == 0.0)
    assert want.sum() == want.size - 1  # only (0 km/h, 0 m/s^2) stays
    for kmh, acc in ((40.0, 0.5), (0.0, -1.0)):
        v = gearsym.check(path, shift, speed_kmh=kmh, accel=acc)
        assert v.feasible is False and v.values["blocked_by"] == "one-way element F1 locks"
    plain = gearsym.map(files["plain"][0], shift, speed_kmh=SPEEDS, accel=ACCELS,
                        boundary=False, figures=False)
    assert np.sum(plain.feasible == 1.0) > 0


@pytest.mark.parametrize("shift", ["2:3", "3:2"])
def test_a_one_way_element_that_overruns_changes_nothing_while_moving(files, shift):
    """f2: F2 overruns in gears 2 and 3 (slip < 0 by hand), so with the vehicle moving
    every cell is the friction Simpson's (the same C-form); at standstill with the output
    turning backwards (a < 0) F2 would lock, and those cells alone are blocked."""
    path, topo = files["f2"]
    assert one_way_slip(topo, "F2", "2") < 0 and one_way_slip(topo, "F2", "3") < 0
    m = gearsym.map(path, shift, speed_kmh=SPEEDS, accel=ACCELS, boundary=False,
                    figures=False)
    plain = gearsym.map(files["plain"][0], shift, speed_kmh=SPEEDS, accel=ACCELS,
                        boundary=False, figures=False)
    k, a = grid(m)
    want = hand_locks(topo, shift, "F2", k, a)
    np.testing.assert_array_equal(want, (k == 0) & (a < 0))
    np.testing.assert_array_equal(m["binding"] == IDLE, want)
    same = ~want
    np.testing.assert_array_equal(m.feasible[same], plain.feasible[same])
    np.testing.assert_array_equal(m["binding"][same], plain["binding"][same])
    assert np.any(m.feasible == 1.0)


def test_boundary_of_a_shift_that_locks_is_none_and_of_one_that_overruns_unchanged(files):
    """gearsym.boundary: f1's 3:1 has no feasible acceleration at any speed (F1 locks with
    the output turning either way), where the friction Simpson's has; f2's 3:2, with F2
    overrunning, has the friction Simpson's limits while the vehicle moves."""
    kw = {"speed_kmh": [0.0, 10.0, 40.0], "accel": "-1.5:1.5:31", "tol": 1e-3}
    locked = gearsym.boundary(files["f1"][0], "3:1", **kw)
    plain = gearsym.boundary(files["plain"][0], "3:1", **kw)
    for side in ("accel_min_mps2", "accel_max_mps2"):
        assert np.all(np.isnan(locked[side])) and np.all(np.isfinite(plain[side]))
    kw["speed_kmh"] = [10.0, 40.0]
    free, plain = (gearsym.boundary(files[v][0], "3:2", **kw) for v in ("f2", "plain"))
    for side in ("accel_min_mps2", "accel_max_mps2"):
        np.testing.assert_array_equal(free[side], plain[side])


def test_the_slip_above_gear_A_speed_is_willis(files):
    """locks_above_gear_A (Theorem 2's speed phase) against the f2 2:3's F2 slip solved by
    hand at arbitrary input and output speeds (CF locked: the front ring turns with the
    input): front set Z_s (w_s - w_out) = -Z_r (w_in - w_out), rear set Z_s (w_s - w_rc) =
    -Z_r (w_out - w_rc), slip = -w_rc; it locks where w_in passes gear-1 speed."""
    from gearsym.numeric.one_way_idle import locks_above_gear_A
    from gearsym.numeric.setup import setup

    path, _ = files["f2"]
    zs, zr = 30.0, 72.0
    sh = setup(path, "2:3", 30.0, accel=0.0).shift
    rng = np.random.default_rng(16)
    w_out = rng.uniform(-50.0, 200.0, 200)
    w_in = w_out * rng.uniform(0.5, 4.0, 200)
    w_s = w_out - zr / zs * (w_in - w_out)
    w_rc = (zs * w_s + zr * w_out) / (zs + zr)
    np.testing.assert_array_equal(locks_above_gear_A(sh, w_out, w_in)["F2"], -w_rc > 0)
    r1 = (zs + 2 * zr) / zr  # gear 1: w_rc = 0
    assert locks_above_gear_A(sh, 1.0, r1 * 1.001)["F2"] and not locks_above_gear_A(
        sh, 1.0, r1 * 0.999)["F2"]


# ------------------------------------------------------------------ the C
pytestmark_c = pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")


@pytest.fixture(scope="module")
def derived(files, tmp_path_factory):
    """A file derived by ``gearsym derive`` into a folder, once: variant -> (folder,
    module)."""
    from gearsym.numeric.loader import load_module

    tmp = tmp_path_factory.mktemp("idle_derive")
    out: dict = {}

    def get(variant: str) -> tuple[str, object]:
        if variant not in out:
            folder = tmp / variant
            r = subprocess.run([sys.executable, "-m", "gearsym", "derive", files[variant][0],
                                "--out", str(folder)], capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
            out[variant] = (str(folder), load_module(str(folder)))
        return out[variant]
    return get


IDLE_OF = r"""#include <stdio.h>
#include "simpson_f1.h"
int main(void)
{
    gearsym_simpson_f1_params p;
    int s;
    gearsym_simpson_f1_default_params(&p);
    for (s = 0; s < GEARSYM_SIMPSON_F1_N_SHIFTS; ++s) {
        printf("%d\n", gearsym_simpson_f1_idle_one_way_of(s, &p));
    }
    printf("%d %d\n", gearsym_simpson_f1_idle_one_way_of(GEARSYM_SIMPSON_F1_N_SHIFTS, &p),
           gearsym_simpson_f1_idle_one_way_of(0, NULL));
    return 0;
}
"""


@pytestmark_c
def test_c_idle_one_way_of_is_the_hand_slips(files, derived, tmp_path):
    """<arch>_idle_one_way_of of f1 at the defaults: FORWARD where a one-way element of
    neither gear slips forward (by hand) in gear A or B, BACKWARD where it slips back, for
    every shift; -1 for an unknown shift, GEARSYM_BAD_INPUT for NULL parameters."""
    folder, mod = derived("f1")
    exe = compile_harness(IDLE_OF, tmp_path, extra=(Path(folder) / "c" / "simpson_f1.c",))
    r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    got = [[int(x) for x in line.split()] for line in r.stdout.splitlines()]
    want = []
    topo = files["f1"][1]
    for shift in mod.SHIFTS:
        a, b = (set(topo["gears"][g]) for g in shift.split(":"))
        flags = 0
        for e, el in topo["elements"].items():
            if el["kind"].startswith("one-way") and e not in a | b:
                for g in shift.split(":"):
                    s = one_way_slip(topo, e, g)
                    flags |= (FORWARD if s > 1e-12 else 0) | (BACKWARD if s < -1e-12 else 0)
        want.append(flags)
    assert got[:-1] == [[w] for w in want]
    assert got[-1] == [-1, BAD_INPUT]
    assert any(w & FORWARD for w in want) and any(w & BACKWARD for w in want)


@pytestmark_c
@pytest.mark.parametrize(("variant", "shift"), [
    ("f1", "3:1"), pytest.param("f2", "3:2", marks=pytest.mark.full)])
def test_c_verdicts_are_the_maps_with_idle_one_way(files, derived, tmp_path, variant, shift):
    """The C verdict and blocked_by with one_way = <arch>_one_way_of | the hand slips' flags,
    cell by cell against the map (Theorem 3 downshifts): blocked (GEARSYM_BLOCKED_IDLE_ONE_
    WAY_LOCKS, not feasible) exactly where the map names the one-way element of neither
    gear; elsewhere the map's verdict."""
    folder, mod = derived(variant)
    stem = f"simpson_{variant}"
    exe = compile_harness(harness_source({**MODULES, stem: mod}), tmp_path,
                          extra=(Path(folder) / "c" / f"{stem}.c",))
    case = Case(folder, shift, {}, stem=stem, mod=mod)
    topo = files[variant][1]
    e = "F1" if variant == "f1" else "F2"
    slips = [one_way_slip(topo, e, g) for g in shift.split(":")]
    case.one_way |= (FORWARD if max(slips) > 0 else 0) | (BACKWARD if min(slips) < 0 else 0)
    m = gearsym.map(folder, shift, speed_kmh=SPEEDS, accel=ACCELS, boundary=False,
                    figures=False)
    cells = [(k, a) for k in m.speed_kmh for a in m.values]
    got = run_harness(exe, [case.request(op, k * KMH, a, 0.0) for k, a in cells
                            for op in ("S", "B")])
    verdict = np.array([int(r[0]) for r in got[::2]]).reshape(m.feasible.shape)
    blocked = np.array([int(r[0]) for r in got[1::2]]).reshape(m.feasible.shape)
    np.testing.assert_array_equal(blocked == BLOCKED_IDLE, m["binding"] == IDLE)
    assert np.all(verdict[blocked == BLOCKED_IDLE] == 0)
    want = np.where(np.isnan(m.feasible), -1, m.feasible)
    c_says = np.where(np.isin(verdict, (0, 1)), verdict, -1)
    assert np.mean(c_says == want) > 0.95


def test_theorem2_speed_phase_that_would_lock_an_idle_one_way_element(tmp_path):
    """Random topology 40 of tests/topogen.py, its 2:3 upshift off a friction element at
    standstill with a = 0: its one-way element E5 (engaged in neither gear) overruns in both
    gears, but its slip's input gain, by hand (test_certify's Willis solution: slip_X = s_in
    r_X + s_out at unit output speed, so s_in = (slip_2 - slip_3) / (r_2 - r_3)), is > 0: with
    the output still, any Delta_M > 0 of Theorem 2's speed phase would lock it. Theorem 2
    needs one, so check and the map say not feasible (they said feasible). Gear 3's one-way
    brake E3 is made a friction brake (the same C-forms): as the on-coming element of
    Theorem 2 a one-way one leaves the theorem without a verdict before this check."""
    from test_certify import gear_speeds
    from topogen import generate

    on = 'E3 = { kind = "one-way-brake", shaft = "s2" }'
    text = generate(40).text
    assert on in text
    text = text.replace(on, on.replace("one-way-brake", "brake"))
    path = tmp_path / "random40.toml"
    path.write_text(text)
    topo = tomllib.loads(text)
    inp = next(n for n, s in topo["shafts"].items() if s.get("role") == "input")
    r = {g: gear_speeds(topo, g)[inp] for g in ("2", "3")}
    slip = {g: one_way_slip(topo, "E5", g) for g in ("2", "3")}
    assert slip["2"] < 0 and slip["3"] < 0
    assert (slip["2"] - slip["3"]) / (r["2"] - r["3"]) > 0
    v = gearsym.check(str(path), "2:3", speed_kmh=0.0, accel=0.0)
    assert v.theorem == "2" and v.values["delta_m_required_rad_s"] > 0
    assert v.feasible is False and v.values["one_way_locks_in_speed_phase"] == "E5"
    m = gearsym.map(str(path), "2:3", speed_kmh="0:40:3", accel="0:1:2", boundary=False)
    assert m["binding"][0, 0] == "one-way element locks in the speed phase"
    assert m.feasible[0, 0] == 0.0
    assert "one-way element locks in the speed phase" not in m["binding"][1:]
