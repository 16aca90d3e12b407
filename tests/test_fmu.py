"""``gearsym fmu``: the source FMU validates (fmpy), compiles, is byte-identical for the same
input, and its model exchange reproduces the forward hybrid simulation
(:mod:`gearsym.numeric.simulate`) driven by the commands of the paper's trajectories
(:func:`gearsym.numeric.forward.commands`) to 1e-6; the locked reactions, two elements locked
included, agree with the gearset's equations written here by hand.

``make test`` runs all of it (about a minute of CPU): one FMU compiled per session (dct, FMI
3.0) for T02, T07, T03 and FMI 2.0 against FMI 3.0, every built-in and docs/topologies file
validated and compiled under both versions, T01 on dct-owc and the 8-speed's lock/unlock
sequence.
"""

from __future__ import annotations

import functools
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from _fmu_driver import CC, Instance, compile_fmu, drive_cs, drive_me  # noqa: E402

from gearsym.builtins import BUILTINS  # noqa: E402
from gearsym.codegen import fmu  # noqa: E402
from gearsym.numeric import forward, simulate, trajectory  # noqa: E402
from gearsym.numeric.loader import load_module  # noqa: E402
from gearsym.paper.scenarios import paper_setup  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DOC_TOPOLOGIES = sorted((ROOT / "docs" / "topologies").glob("*.toml"))
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")


def _validate(path: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return validate_fmu(str(path))


@pytest.fixture(scope="session")
def dct_fmu(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fmu") / "dct.fmu"
    fmu.build("dct", out, "3")
    return out


@pytest.fixture(scope="session")
def dct_dir(dct_fmu, tmp_path_factory) -> Path:
    if CC is None:
        pytest.skip("no C compiler")
    return compile_fmu(dct_fmu, tmp_path_factory.mktemp("fmu-build"))


@pytest.mark.parametrize("arch", ["dct", "dct-owc"])
def test_builtin_validates(arch, tmp_path):
    out = tmp_path / f"{arch}.fmu"
    fmu.build(arch, out, "3")
    assert _validate(out) == []


@pytest.mark.parametrize("fmi", ["3", "2"])
@pytest.mark.parametrize("arch", [*sorted(BUILTINS), *(str(p) for p in DOC_TOPOLOGIES)],
                         ids=lambda a: Path(a).stem)
def test_every_file_validates_and_compiles(arch, fmi, tmp_path):
    out = tmp_path / f"{Path(arch).stem}.fmu"
    fmu.build(arch, out, fmi)
    assert _validate(out) == []
    if CC is not None:
        d = compile_fmu(out, tmp_path)
        assert any((d / "binaries").glob("*/*.so"))


def test_archive_is_deterministic_and_complete(dct_fmu, tmp_path):
    again = tmp_path / "again.fmu"
    fmu.build("dct", again, "3")
    assert again.read_bytes() == dct_fmu.read_bytes()
    with zipfile.ZipFile(dct_fmu) as z:
        names = z.namelist()
        assert {i.date_time for i in z.infolist()} == {fmu.ZIP_TIME}
        md = z.read("modelDescription.xml").decode()
    assert names[0] == "modelDescription.xml" and names[1:] == sorted(names[1:])
    assert "sources/buildDescription.xml" in names
    assert {"sources/dct.c", "sources/gearsym_vehicle.c", "sources/gearsym_fmu_model.c",
            "sources/gearsym_fmu_fmi3.c"} <= set(names)
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(dct_fmu)).modelVariables}
    for v in variables.values():
        assert v.description, v.name
    # the topology file's names, every parameter tunable with its unit and default
    assert variables["I_m"].causality == "parameter" and variables["I_m"].variability == \
        "tunable" and variables["I_m"].unit == "kg.m2" and float(variables["I_m"].start) == 0.3
    assert variables["vehicle.m"].unit == "kg" and variables["driveline.k"].unit == "N.m/rad"
    for name in ("motor.T_command", "C1.capacity", "C2.capacity", "road.alpha", "shift"):
        assert variables[name].causality == "input", name
    for name in ("C1.T", "C2.slip", "C1.locked", "vehicle.v", "vehicle.a", "vehicle.jerk",
                 "g1.w"):
        assert variables[name].causality == "output", name
    assert 'fmiVersion="3.0"' in md


def test_cli_writes_and_refuses(tmp_path, capsys):
    from gearsym.cli import main

    out = tmp_path / "x.fmu"
    assert main(["fmu", "dct", "--out", str(out), "--fmi", "2"]) == 0
    assert out.is_file() and _validate(out) == []
    bad = (ROOT / "src" / "gearsym" / "builtin" / "dct.toml").read_text().replace(
        "C2 = {", "motor = {").replace('2 = ["C2"]', '2 = ["motor"]')
    (tmp_path / "bad.toml").write_text(bad)
    capsys.readouterr()
    assert main(["fmu", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "bad.fmu")]) == 2
    err = capsys.readouterr().err
    assert "cannot represent" in err and "motor.T" in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not (tmp_path / "bad.fmu").exists()



def test_hostile_title_stays_valid_xml(tmp_path):
    """A title (the one free text of a topology file) with a control character, markup and a
    bidirectional override: escaped, and the modelDescription still validates."""
    text = (ROOT / "src" / "gearsym" / "builtin" / "dct.toml").read_text()
    text = text.replace('title = "Two-speed parallel-shaft dual-clutch transmission"',
                        'title = "a \\u0001 <b>&amp;\\\" ]]> \\u202e"')
    (tmp_path / "hostile.toml").write_text(text)
    out = tmp_path / "hostile.fmu"
    fmu.build(str(tmp_path / "hostile.toml"), out, "3")
    assert _validate(out) == []
    with zipfile.ZipFile(out) as z:
        md = z.read("modelDescription.xml").decode()
    assert "\\x01" in md and "&lt;b&gt;&amp;amp;" in md and "\\u202e" in md
    assert "\x01" not in md and "\u202e" not in md


# ---------------------------------------------------------------- the equations, by hand
@needs_cc
def test_locked_reactions_match_the_gearset_by_hand(dct_dir):
    """dct (docs: input shaft I_m, c_m; output shaft I_out, c_o; C1 to the output through
    i1, C2 through i2; torque T of an element acts -T on the input, +i T on the output):

        I_m w_in' = T_m - c_m w_in - T_1 - T_2,   I_out w_out' = i1 T_1 + i2 T_2 - c_o w_out - T_s

    In gear 1 (C1 locked, w_in = i1 w_out, C2 slipping with T_2 = +cap):
        (I_out + I_m i1^2) w_out' = i1 T_m - (c_m i1^2 + c_o) w_out + (i2 - i1) T_2 - T_s.
    At standstill with both locked (w_in = w_out = 0, no acceleration):
        T_1 + T_2 = T_m,  i1 T_1 + i2 T_2 = T_s.
    """
    I_m, I_out, c_m, c_o, i1, i2 = 0.3, 0.05, 0.02, 0.04, 12.0, 6.0
    k, d = 8.0e3, 40.0
    inst = Instance(dct_dir)
    w_out, twist, w_v, T_m, cap2 = 30.0, 0.02, 29.9, 120.0, 35.0
    inst.set({"driveline.k": k, "driveline.d": d, "input.w": i1 * w_out, "output.w": w_out,
              "driveline.twist": twist, "wheel.w": w_v, "motor.T_command": T_m,
              "C1.capacity": 5000.0, "C2.capacity": cap2})
    inst.start(0.0)
    assert inst.locked(["C1", "C2"]) == [True, False]
    T_s = k * twist + d * (w_out - w_v)
    dw_out = (i1 * T_m - (c_m * i1 ** 2 + c_o) * w_out + (i2 - i1) * cap2 - T_s) / (
        I_out + I_m * i1 ** 2)
    dx = inst.derivatives()
    assert dx[1] == pytest.approx(dw_out, rel=1e-12)
    assert dx[0] == pytest.approx(i1 * dw_out, rel=1e-12)
    T1 = T_m - c_m * i1 * w_out - cap2 - I_m * i1 * dw_out
    assert inst.get(["C1.T", "C2.T"]) == pytest.approx([T1, cap2], rel=1e-12)

    tie = Instance(dct_dir)
    T_m, twist = 60.0, 0.05
    tie.set({"driveline.k": k, "driveline.d": d, "input.w": 0.0, "output.w": 0.0,
             "driveline.twist": twist, "wheel.w": 0.0, "motor.T_command": T_m,
             "C1.capacity": 5000.0, "C2.capacity": 5000.0})
    tie.start(0.0)
    assert tie.locked(["C1", "C2"]) == [True, True]
    T_s = k * twist
    T2 = (T_s - i1 * T_m) / (i2 - i1)
    assert tie.get(["C1.T", "C2.T"]) == pytest.approx([T_m - T2, T2], rel=1e-12)
    assert tie.derivatives()[:2] == pytest.approx([0.0, 0.0], abs=0)


# ---------------------------------------------------------------- against the simulation
TRAJECTORIES = {
    "T01": (1, lambda s: trajectory.one_way_upshift(s.shift, s.scenario, s.motor)),
    "T02": (1, lambda s: trajectory.friction_upshift(s.shift, s.scenario, s.motor,
                                                     dTdt_max=s.vehicle.dTdt_max)),
    "T07": (2, lambda s: trajectory.power_on_downshift(s.shift, s.scenario, s.motor,
                                                       dTdt_max=s.vehicle.dTdt_max)),
    "T03": (3, lambda s: trajectory.braking_downshift(s.shift, s.scenario, s.motor)),
}
COMPARED = {"input.w": "w_in", "output.w": "w_out", "wheel.w": "w_v", "vehicle.v": "v",
            "vehicle.a": "accel", "vehicle.jerk": "jerk", "motor.T": "T_m",
            "driveline.T": "T_s"}


ARCH_OF = {"T01": "dct-owc"}  # the others are on dct
#: The agreement asked of each trajectory, relative to each output's largest value: 1e-6;
#: on T01 1e-4, because the on-coming element's slip reaches zero almost tangentially there,
#: so the lock time is an integration's error over a small slip rate: the simulation against
#: itself (rtol 1e-9 against 1e-11) moves its lock by 1e-7 s and its jerk by 1.1e-5 of the
#: largest, and the FMU's (measured 2.5e-5) lies within that spread.
TOLERANCE = {"T01": 1e-4}


@functools.cache
def _reference(key):
    """The setup, trajectory and forward simulation of a paper trajectory (once a session)."""
    number, make = TRAJECTORIES[key]
    s = paper_setup(number, ARCH_OF.get(key, "dct"))
    tr = make(s)
    return s, tr, forward.run(s, tr)[0]


def _compare(dct_dir, key):
    s, tr, res = _reference(key)
    T_m, cap_A, cap_B, breaks = forward.commands(tr)
    a, b = s.shift.off, s.shift.on
    y0 = simulate.no_jerk_initial_state(s.shift, s.vehicle,
                                        replace(s.scenario, w_out0=float(tr.w_out[0])))
    shift_no = list(load_module(ARCH_OF.get(key, "dct")).SHIFTS).index(s.shift.name) + 1
    names = [*COMPARED, f"{a}.T", f"{b}.T", f"{a}.slip", f"{b}.slip"]
    veh = s.vehicle
    params = {"vehicle.m": veh.m, "vehicle.r_w": veh.r_w, "driveline.k": veh.k,
              "driveline.d": veh.d, "motor.T_max": veh.T_max, "motor.P_max": veh.P_max}
    inst_inputs = {"motor.T_command": T_m, f"{a}.capacity": cap_A, f"{b}.capacity": cap_B}
    rows, switches = drive_me(dct_dir, s.shift, veh, inst_inputs, (0.0, float(tr.t[-1])), y0,
                              (a, b), names, breaks=breaks, params=params, shift=shift_no)
    # the simulation's samples at the same grid times (it samples each twice at a switch)
    idx = np.searchsorted(res.t, rows[:, 0])
    assert np.all(res.t[idx] == rows[:, 0])
    ref = {**{n: getattr(res, k) for n, k in COMPARED.items()}, f"{a}.T": res.T_A,
           f"{b}.T": res.T_B, f"{a}.slip": res.slip_A, f"{b}.slip": res.slip_B}
    for j, n in enumerate(names):
        r = ref[n][idx]
        scale = max(1.0, float(np.max(np.abs(ref[n]))))
        err = np.max(np.abs(rows[:, j + 1] - r)) / scale
        assert err < TOLERANCE.get(key, 1e-6), (key, n, err)
    # the same mode switches, at the same times
    assert len(switches) == len(res.switches)
    assert np.allclose(switches, [sw.t for sw in res.switches], rtol=0, atol=1e-7)


@needs_cc
def test_model_exchange_reproduces_the_simulation_T02(dct_dir):
    _compare(dct_dir, "T02")


@needs_cc
@pytest.mark.parametrize("key", ["T07", "T03"])
def test_model_exchange_reproduces_the_simulation(dct_dir, key):
    _compare(dct_dir, key)


@needs_cc
def test_model_exchange_reproduces_the_simulation_one_way_T01(tmp_path):
    """T01 on dct-owc: the off-going element is one-way (it freewheels when its reaction
    would reverse)."""
    out = tmp_path / "dct_owc.fmu"
    fmu.build("dct-owc", out, "3")
    _compare(compile_fmu(out, tmp_path), "T01")



#: Co-simulation against the simulation: the FMU integrates with its own adaptive
#: Dormand-Prince 5(4) (tolerance 1e-9) and locates its events, but its inputs are held over
#: each communication step (h = 1e-4 s, at the mid-step value) where the simulation's are
#: piecewise linear. That is second order in h for the states (measured 2e-7 of the largest
#: speed on T02) and moves an event by a fraction of h where a held input sets its time; the
#: jerk, which jumps at every event, is the most sensitive output (3e-5 of its largest value
#: on T02). Hence 1e-4, relative to each output's largest value.
CS_TOLERANCE = 1e-4


@needs_cc
def test_co_simulation_reproduces_the_simulation_T02(dct_dir):
    s, tr, res = _reference("T02")
    T_m, cap_A, cap_B, breaks = forward.commands(tr)
    y0 = simulate.no_jerk_initial_state(s.shift, s.vehicle,
                                        replace(s.scenario, w_out0=float(tr.w_out[0])))
    names = [*COMPARED, "C1.T", "C2.T"]
    rows = drive_cs(dct_dir, {"motor.T_command": T_m, "C1.capacity": cap_A,
                              "C2.capacity": cap_B}, (0.0, float(tr.t[-1])), y0, names,
                    breaks=breaks, h=1e-4)
    grid = res.t[np.r_[True, np.diff(res.t) > 0]]  # one sample per time
    grid = grid[np.isclose(grid / 1e-3, np.round(grid / 1e-3), rtol=0, atol=1e-6)]
    ref = {**{n: getattr(res, k) for n, k in COMPARED.items()}, "C1.T": res.T_A,
           "C2.T": res.T_B}
    idx = np.searchsorted(res.t, grid)
    for j, n in enumerate(names):
        got = np.interp(grid, rows[:, 0], rows[:, j + 1])
        scale = max(1.0, float(np.max(np.abs(ref[n]))))
        err = np.max(np.abs(got - ref[n][idx])) / scale
        assert err < CS_TOLERANCE, (n, err)



@needs_cc
@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_fmi2_upshifts_like_fmi3(tmp_path, dct_dir, fmi_type):
    """The FMI 2.0 FMU, simulated by fmpy, gives the FMI 3.0 FMU's results on the upshift of
    docs/fmu.md: the same C model behind both glues."""
    from fmpy import simulate_fmu

    out = tmp_path / "dct.fmu"
    fmu.build("dct", out, "2")
    d2 = compile_fmu(out, tmp_path)
    w = 10.0 / 0.3
    start = {"input.w": 12 * w, "output.w": w, "wheel.w": w}
    commands = np.array(
        [(0.0, 50.0, 2000.0, 0.0), (0.3, 50.0, 2000.0, 0.0), (0.6, 50.0, 0.0, 1500.0),
         (1.5, 50.0, 0.0, 1500.0)],
        dtype=[("time", float), ("motor.T_command", float), ("C1.capacity", float),
               ("C2.capacity", float)])
    names = ["input.w", "output.w", "C1.locked", "C2.locked", "vehicle.a", "C2.T"]
    results = [simulate_fmu(str(d), fmi_type=fmi_type, start_values=start, input=commands,
                            stop_time=1.5, output_interval=1e-3, relative_tolerance=1e-6,
                            output=names) for d in (dct_dir, d2)]
    for n in names:
        assert np.array_equal(results[0][n], results[1][n]), n
    assert bool(results[1]["C2.locked"][-1])


# ---------------------------------------------------------------- docs/fmu.md
@needs_cc
def test_docs_example_runs_and_upshifts(dct_dir, capsys):
    """The Python example of docs/fmu.md, on the compiled FMU: it ends in gear 2, where the
    input turns i2 = 6 times the output (the dct's gear-2 mesh, docs: C2 to the output
    through i2) with C2 locked and C1 open."""
    text = (ROOT / "docs" / "fmu.md").read_text(encoding="utf-8")
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    line = 'fmu = "dct.fmu"'
    assert line in code
    namespace: dict = {}
    exec(compile(code.replace(line, f"fmu = {str(dct_dir)!r}"), "docs/fmu.md", "exec"),
         namespace)
    out = capsys.readouterr().out
    result = namespace["result"]
    assert bool(result["C2.locked"][-1]) and not bool(result["C1.locked"][-1])
    assert result["input.w"][-1] / result["output.w"][-1] == pytest.approx(6.0, rel=1e-9)
    assert "in gear 2 the input turns 6.000 times the output" in out
    assert 0.3 < namespace["lock"] < 1.5


# ---------------------------------------------------------------- through the gears
@needs_cc
@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_eight_speed_locks_and_unlocks_through_every_gear(tmp_path, fmi_type):
    """zf8hp, 1 to 8 under 150 N m: in each shift the on-coming element's capacity ramps up
    while the off-going one's ramps down; `shift` steps to the next shift once the on-coming
    element is locked. fmpy's importer (CVode for model exchange) runs it without a solver
    failure, and each gear ends locked at its ratio."""
    from fmpy import simulate_fmu

    path = str(ROOT / "docs" / "topologies" / "zf8hp.toml")
    out = tmp_path / "zf8hp.fmu"
    fmu.build(path, out, "3")
    d = compile_fmu(out, tmp_path)
    m = load_module(path)
    gears = [str(g) for g in range(1, 9)]
    names = list(m.SHIFTS)
    def call(fn):
        import inspect

        return fn(**{n: m.PARAMETERS[n] for n in inspect.signature(fn).parameters})

    ratio = {g: float(r) for g, r in call(m.ratios).items()}
    F = float(call(m.final_drive)["F"])
    hi, T = 3000.0, 1.0
    elements = sorted({e for g in gears for e in m.GEARS[g]})

    def capacity(e, t):
        k = min(int(t // T), 6)
        a, b = gears[k], gears[k + 1]
        off = (set(m.GEARS[a]) - set(m.GEARS[b])).pop()
        on = (set(m.GEARS[b]) - set(m.GEARS[a])).pop()
        s = float(np.clip((t - k * T - 0.1) / 0.3, 0.0, 1.0))
        if e == off:
            return hi * (1 - s)
        if e == on:
            return hi * s
        return hi if e in m.GEARS[a] else 0.0

    rows = []
    for k in range(7):
        for dt in (0.0, 0.1, 0.4):
            t = k * T + dt
            rows.append((t, 150.0, *(capacity(e, t) for e in elements),
                         names.index(f"{gears[k]}:{gears[k + 1]}") + 1))
        if k < 6:  # the step of `shift` at the end of the shift, in gear
            t = (k + 1) * T
            rows.append((t, 150.0, *(capacity(e, t - 1e-9) for e in elements),
                         names.index(f"{gears[k]}:{gears[k + 1]}") + 1))
    rows.append((7 * T, 150.0, *(capacity(e, 7 * T - 1e-9) for e in elements), rows[-1][-1]))
    signal = np.array(rows, dtype=[("time", float), ("motor.T_command", float),
                                   *((f"{e}.capacity", float) for e in elements),
                                   ("shift", np.int32)])
    v0 = 3.0
    w_out = F * v0 / 0.3
    start = {"input.w": ratio["1"] * w_out, "output.w": w_out, "wheel.w": v0 / 0.3,
             "shift": names.index("1:2") + 1}
    result = simulate_fmu(str(d), fmi_type=fmi_type, start_values=start, input=signal,
                          stop_time=7 * T, output_interval=1e-3, relative_tolerance=1e-6,
                          output=["input.w", "output.w", *(f"{e}.locked" for e in elements)])
    assert result["time"][-1] == pytest.approx(7 * T)
    for k in range(7):
        i = np.searchsorted(result["time"], (k + 1) * T - 0.02)
        b = gears[k + 1]
        for e in elements:
            assert bool(result[f"{e}.locked"][i]) == (e in m.GEARS[b]), (b, e)
        assert result["input.w"][i] / result["output.w"][i] == pytest.approx(ratio[b], rel=1e-6)
