"""The paper's figures, recomputed, checked as numbers (issue: gearsym reproduce), and the
index page opened in headless Chromium."""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from gearsym.numeric import trajectory
from gearsym.paper import report
from gearsym.paper.scenarios import paper_setup

P_MAX = 200e3


@pytest.fixture(scope="module")
def trajs():
    return report.paper_trajectories()


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    report.reproduce(out, progress=lambda what: None)
    return out


def test_T01_needs_more_than_the_motor_power(trajs):
    tr, _ = trajs["T01"]
    torque = tr.phase == "torque"
    assert tr.P_m[torque].max() > P_MAX
    assert tr.saturated[torque].any()


def test_T02_stays_within_the_motor_power(trajs):
    tr, _ = trajs["T02"]
    assert tr.P_m.max() <= P_MAX * (1 + 1e-9)
    assert not tr.saturated.any()
    # Theorem 2's condition along the trajectory: the off-going clutch never reverses.
    transfer = tr.phase == "torque"
    assert np.all(tr.w_in[transfer] - tr.r_A * tr.w_out[transfer] >= -1e-6)


def test_T05_full_model_couples_lengthens_and_loads_clutch_2(trajs):
    full, ideal = trajs["T05"]
    # the same Delta_M target, unless the full model cannot even reach it
    target = min(ideal.info["delta_m_rad_s"], full.info["delta_m_max_rad_s"])
    assert full.info["delta_m_rad_s"] == pytest.approx(target)
    # coupling: in the speed phase T_1 moves with T_m in the full model, not in the ideal one.
    # T_1 also follows the road load, which grows with the speed (smoothly in time): the
    # coupling is the coefficient of T_m in a least-squares fit of T_1 on (1, T_m, t, t^2).
    def coupling(tr):
        speed = tr.phase == "speed"
        t = tr.t[speed]
        basis = np.column_stack([np.ones_like(t), tr.T_m[speed], t, t * t])
        coef, *_ = np.linalg.lstsq(basis, tr.T_A[speed], rcond=None)
        assert np.ptp(tr.T_m[speed]) > 1.0  # T_m varies: the fit can see a coupling
        return abs(coef[1])
    assert coupling(full) > 0.1
    assert coupling(ideal) < 1e-9
    assert full.info["speed_phase_s"] > ideal.info["speed_phase_s"]
    inertia_full = np.abs(full.T_B[full.phase == "inertia"]).max()
    inertia_ideal = np.abs(ideal.T_B[ideal.phase == "inertia"]).max()
    assert inertia_full > inertia_ideal


def test_T07_synchronises_at_the_theorem_3_time(trajs):
    from gearsym.numeric import theorem3
    from gearsym.numeric.setup import setup
    from gearsym.paper.scenarios import TABLE3

    tr, _ = trajs["T07"]
    row = TABLE3[1]
    # the trajectory's inertia phase starts after PRE seconds in gear A, at the scenario's
    # own state (issue 8.4: one scenario, one verdict)
    s = setup("dct", "down", row.speed_kmh, accel=row.accel)
    v = theorem3.theorem3(s.shift, s.scenario, s.motor)
    assert tr.info["sync_time_s"] == pytest.approx(v.values["sync_time_s"], rel=2e-3)


def test_T03_one_way_would_carry_negative_torque(trajs):
    tr, _ = trajs["T03"]
    assert tr.T_B.min() < 0  # clutch 1 brakes: only a friction clutch can
    assert not tr.saturated.any()
    s = paper_setup(3, "dct-owc")
    owc = trajectory.braking_downshift(s.shift, s.scenario, s.motor)
    assert owc.saturated.any()


def test_outputs_written(results):
    names = ["T01", "T02", "T07", "T03", "T05", "LIM1", "LIM2", "LIMdownshift"]
    for n in names:
        assert (results / f"{n}.png").stat().st_size > 5000
        assert (results / f"{n}.svg").read_text().lstrip().startswith("<?xml")
    t4 = json.loads((results / "table4.json").read_text())
    cells = {(r["scenario"], r["architecture"]): (r["theorem"], r["feasible"]) for r in t4}
    assert cells[(1, "dct-owc")] == ("1", False)
    assert cells[(1, "dct")] == ("2", True)
    assert cells[(2, "dct")][0] == cells[(2, "dct-owc")][0] == "3"
    assert cells[(3, "dct-owc")] == ("regen", False)
    assert cells[(3, "dct")] == ("regen", True)
    rows = (results / "T02.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,phase,")
    assert len(rows) > 300


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_index_html_shows_every_image(results):
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("Debian's chromium is not installed; .ci/run installs it")
        pytest.skip("chromium not installed (apt-get install chromium)")
    page = (results / "index.html").read_text()
    probe = page.replace("</body>", """<script>
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src);
  const out = document.createElement('pre');
  out.id = 'probe';
  out.textContent = 'IMAGES ' + imgs.length + ' BROKEN ' + bad.length + ' ' + bad.join(' ');
  document.body.appendChild(out);
});
</script></body>""")
    check = results / "index_probe.html"
    check.write_text(page if probe == page else probe)
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={results / 'chrome-profile'}",
           "--virtual-time-budget=10000", "--dump-dom", check.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120).stdout
    marker = '<pre id="probe">IMAGES '
    assert marker in dom, dom[-2000:]
    line = dom.split(marker, 1)[1].split("</pre>", 1)[0]
    words = line.split()
    n_images, n_broken = int(words[0]), int(words[2])
    figures = page.count("<figure")
    assert n_images == figures >= 8
    assert n_broken == 0, line


@pytest.fixture(scope="module")
def simulated(trajs):
    from gearsym.numeric import forward

    return {name: forward.run(report.SETUPS[name](), tr)[1] for name, (tr, _) in trajs.items()}


@pytest.mark.parametrize("name", ["T02", "T07", "T03"])
def test_forward_simulation_follows_feasible_trajectories(simulated, name):
    """Stated tolerance: 0.02 m/s^2 (the trajectories hold the road load at its start value,
    Definition 1's approximation, which the simulation does not) and 0.5 rad/s."""
    m = simulated[name]
    assert m["max_accel_error_mps2"] < 0.02
    assert m["max_motor_speed_error_rad_s"] < 0.5
    assert m["hole_duration"] == 0.0
    assert m["clipped_time"] == 0.0


def test_forward_simulation_shows_the_torque_hole_of_T01(simulated):
    m = simulated["T01"]
    assert m["clipped_time"] > 0.05  # the motor saturates in the torque phase
    assert m["hole_duration"] > 0.05 and m["hole_depth_rel"] > 0.1
    assert m["vdv"] > 10 * simulated["T02"]["vdv"]
