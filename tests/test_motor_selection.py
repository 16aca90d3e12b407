"""Motor selection of the paper's section 3.1 against hand computations.

The road load is recomputed here from the physics, F = 1/2 rho A_f C_d v^2 + m g C_r cos(alpha)
+ m g sin(alpha), with the grade in percent as tan(alpha) * 100 and the gross mass of 8500 kg;
the module under test uses the generated road load. The paper's published motors (200 kW,
700 N m, 8000 rpm; 200 kW, 450 N m, 8000 rpm) and its 36 % are the oracles of the selection.
"""

from __future__ import annotations

import json
import math
import re
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from gearsym.numeric.vehicle import load_vehicle
from gearsym.paper import motor_selection as ms

RHO, A_F, C_D, C_R, G, R_W = 1.2, 6.0, 0.7, 0.007, 9.81, 0.3  # paper Table 1 (rho, g assumed)
MASS = 8500.0
SVG = "{http://www.w3.org/2000/svg}"


def force(v_kmh: float, grade_pct: float, m: float = MASS) -> float:
    """Road-load force at the wheel (N), by hand."""
    v = v_kmh / 3.6
    alpha = math.atan(grade_pct / 100.0)
    return (0.5 * RHO * A_F * C_D * v**2 + m * G * C_R * math.cos(alpha)
            + m * G * math.sin(alpha))


def motor_rpm(v_kmh: float, ratio: float) -> float:
    return ratio * (v_kmh / 3.6) / R_W * 60.0 / (2.0 * math.pi)


SPEC1, SPEC2, SPEC3 = (20.0, 20.0), (110.0, 0.0), (90.0, 5.0)  # (km/h, %)


@pytest.fixture(scope="module")
def vehicle():
    return ms.gross(load_vehicle())


@pytest.fixture(scope="module")
def designs():
    return ms.paper_designs()


def row(req: dict, number: int) -> dict:
    (r,) = [r for r in req["specs"] if r["spec"].number == number]
    return r


def test_gross_mass_replaces_the_half_payload_mass(vehicle):
    assert load_vehicle().m == 6500.0
    assert vehicle.m == MASS
    assert (vehicle.r_w, vehicle.A_f, vehicle.C_d, vehicle.C_r) == (R_W, A_F, C_D, C_R)


def test_paper_specs_are_table_2():
    got = [(s.number, round(s.v_kmh, 12), round(s.grade, 12), s.duration) for s in ms.PAPER_SPECS]
    assert got == [(1, 20.0, 20.0, "< 1 min"), (2, 110.0, 0.0, "continuous"),
                   (3, 90.0, 5.0, "< 1 min")]
    # The grade is tan(alpha), not alpha: 20 % is 11.31 degrees.
    assert math.degrees(ms.PAPER_SPECS[0].alpha) == pytest.approx(11.3099, abs=1e-4)


def test_generated_road_load_matches_hand_physics(vehicle):
    v_kmh = np.array([0.0, 20.0, 55.0, 90.0, 110.0])
    for grade in (0.0, 5.0, 20.0, -3.0):
        got = ms.wheel_torque(vehicle, v_kmh / 3.6, math.atan(grade / 100))
        want = [R_W * force(v, grade) for v in v_kmh]
        np.testing.assert_allclose(got, want, rtol=1e-13)


def test_spec1_wheel_torque(designs):
    single, two = designs
    want = R_W * force(*SPEC1)
    assert want == pytest.approx(5100.98, abs=0.01)
    assert row(single, 1)["T_wheel"] == pytest.approx(want, rel=1e-12)
    assert row(two, 1)["T_wheel"] == pytest.approx(want, rel=1e-12)
    assert row(single, 1)["F_wheel"] == pytest.approx(force(*SPEC1), rel=1e-12)


def test_spec1_motor_torque_fits_the_paper_choices(designs):
    single, two = designs
    t75 = R_W * force(*SPEC1) / 7.5
    t12 = R_W * force(*SPEC1) / 12.0
    assert 650.0 < t75 <= 700.0  # rounds up to the paper's 700 N m
    assert 400.0 < t12 <= 450.0  # rounds up to the paper's 450 N m
    assert row(single, 1)["T_motor"] == pytest.approx(t75, rel=1e-12)
    assert row(two, 1)["ratio"] == 12.0  # the extreme grade is driven in first gear
    assert row(two, 1)["T_motor"] == pytest.approx(t12, rel=1e-12)
    assert single["T_req"] == pytest.approx(t75, rel=1e-12)
    assert two["T_req"] == pytest.approx(t12, rel=1e-12)
    assert single["sets"]["torque"] == two["sets"]["torque"] == 1


def test_spec3_sets_the_power_under_200_kw(designs):
    single, two = designs
    p3 = force(*SPEC3) * SPEC3[0] / 3.6
    assert 150e3 < p3 < 200e3
    for req in designs:
        assert row(req, 3)["P"] == pytest.approx(p3, rel=1e-12)
        assert req["P_req"] == pytest.approx(p3, rel=1e-12)
        assert req["sets"]["power"] == 3
    # spec 1 needs less power than spec 3, spec 2 (continuous) less still
    assert row(single, 1)["P"] == pytest.approx(force(*SPEC1) * 20 / 3.6, rel=1e-12)
    assert row(single, 2)["P"] == pytest.approx(force(*SPEC2) * 110 / 3.6, rel=1e-12)
    assert row(single, 2)["P"] < row(single, 1)["P"] < p3


def test_spec2_motor_speed_under_8000_rpm(designs):
    single, two = designs
    n75, n6 = motor_rpm(110.0, 7.5), motor_rpm(110.0, 6.0)
    assert 7000.0 < n75 < 8000.0
    assert n6 < 8000.0
    assert row(single, 2)["w_motor"] / ms.RPM == pytest.approx(n75, rel=1e-12)
    assert row(two, 2)["ratio"] == 6.0  # the highway specs use top gear
    assert row(two, 2)["w_motor"] / ms.RPM == pytest.approx(n6, rel=1e-12)
    assert row(two, 3)["w_motor"] / ms.RPM == pytest.approx(motor_rpm(90.0, 6.0), rel=1e-12)
    assert single["sets"]["speed"] == two["sets"]["speed"] == 2


def test_selected_motors_are_the_papers(designs):
    single, two = designs
    m1, m2 = single["motor"], two["motor"]
    assert (m1.P_max, m1.T_max) == (200e3, 700.0)
    assert m1.n_max == pytest.approx(8000.0, abs=1e-9)
    assert (m2.P_max, m2.T_max) == (200e3, 450.0)
    assert m2.n_max == pytest.approx(8000.0, abs=1e-9)
    for got, paper in ((m1, ms.PAPER_MOTOR_SINGLE), (m2, ms.PAPER_MOTOR_TWO)):
        assert got.as_dict() == pytest.approx(paper.as_dict(), abs=1e-9)


def test_two_speed_speed_limit_comes_from_the_kept_frame(vehicle):
    # Its own requirement (5836 rpm in top gear) rounds to 6000 rpm: the paper's 8000 rpm is
    # the single-speed motor's, kept ("the same power and speed limit requirements").
    alone = ms.requirements(vehicle, ms.TWO_SPEED)["motor"]
    assert (alone.P_max, alone.T_max) == (200e3, 450.0)
    assert alone.n_max == pytest.approx(6000.0, abs=1e-9)


def test_selected_motors_hold_every_spec(designs):
    # Independent check of the map min(T_max, P_max / w) at each spec, by hand.
    for req, (P, T, n), ratios in ((designs[0], (200e3, 700.0, 8000.0), {1: 7.5, 2: 7.5, 3: 7.5}),
                                   (designs[1], (200e3, 450.0, 8000.0), {1: 12.0, 2: 6.0,
                                                                         3: 6.0})):
        for number, (v_kmh, grade) in zip((1, 2, 3), (SPEC1, SPEC2, SPEC3)):
            i = ratios[number]
            n_m = motor_rpm(v_kmh, i)
            w = n_m * 2 * math.pi / 60
            assert n_m <= n
            assert min(T, P / w) >= R_W * force(v_kmh, grade) / i
            assert row(req, number)["meets"]


def test_rounding_rule_is_not_a_finer_power_step(designs):
    # 158 kW: a 10 kW step would give 160 kW, so the paper's 200 kW needs the 50 kW step.
    p3 = force(*SPEC3) * SPEC3[0] / 3.6
    assert math.ceil(p3 / 10e3) * 10e3 == 160e3
    assert math.ceil(p3 / 50e3) * 50e3 == 200e3
    assert ms.select_motor(701.0, 201e3, 8001 * ms.RPM).as_dict() == pytest.approx(
        {"P_max_kW": 250.0, "T_max_Nm": 750.0, "n_max_rpm": 9000.0})
    assert ms.select_motor(700.0, 200e3, 8000 * ms.RPM).T_max == 700.0  # exact multiples stay


def test_motor_torque_map():
    m = ms.PAPER_MOTOR_TWO
    w_base = 200e3 / 450.0
    assert m.torque(0.5 * w_base) == 450.0
    assert m.torque(1.5 * w_base) == pytest.approx(300.0)  # 6366 rpm, power-limited
    assert math.isnan(m.torque(8001 * ms.RPM))


def test_volume_claim(designs):
    single, two = designs
    assert 1 - 450 / 700 == pytest.approx(0.357142857)
    assert ms.volume_ratio(two["motor"], single["motor"]) == pytest.approx(450 / 700)
    assert round(100 * ms.volume_reduction(two["motor"], single["motor"])) == 36


def test_table2_is_json_and_agrees_with_hand():
    t = json.loads(json.dumps(ms.table2()))
    s1 = t["single_speed"]["specs"][0]
    assert s1["T_wheel_Nm"] == pytest.approx(R_W * force(*SPEC1), rel=1e-12)
    assert s1["T_motor_Nm"] == pytest.approx(R_W * force(*SPEC1) / 7.5, rel=1e-12)
    s3 = t["two_speed"]["specs"][2]
    assert s3["P_kW"] == pytest.approx(force(*SPEC3) * 25 / 1e3, rel=1e-12)
    assert s3["n_motor_rpm"] == pytest.approx(motor_rpm(90, 6), rel=1e-12)
    assert t["single_speed"]["motor"] == t["paper"]["single_speed"]
    assert t["two_speed"]["motor"] == t["paper"]["two_speed"]
    assert round(t["volume_reduction_pct"]) == t["paper"]["volume_reduction_pct"] == 36
    assert t["two_speed_without_frame"]["n_max_rpm"] == 6000.0


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    return ms.figures(tmp_path_factory.mktemp("maps"))


def test_figures_written(written):
    assert sorted(p.name for p in written) == ["map1.png", "map1.svg", "map2.png", "map2.svg"]
    for p in written:
        if p.suffix == ".png":
            data = p.read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n"
            width, height = struct.unpack(">II", data[16:24])
            assert (width, height) == (1140, 720)  # 7.6 x 4.8 in at 150 dpi (legend outside)
            assert len(data) > 20000  # a drawn figure, not a blank canvas


def _group(root: ET.Element, gid: str) -> ET.Element:
    (group,) = [g for g in root.iter(f"{SVG}g") if g.get("id") == gid]
    return group


def _markers(root: ET.Element, gid: str) -> list[tuple[float, float]]:
    return [(float(u.get("x")), float(u.get("y"))) for u in _group(root, gid).iter(f"{SVG}use")]


def _vertices(root: ET.Element, gid: str) -> np.ndarray:
    (path,) = _group(root, gid).iter(f"{SVG}path")
    return np.array([[float(a), float(b)] for a, b in
                     re.findall(r"[ML] (-?[\d.]+) (-?[\d.]+)", path.get("d"))])


@pytest.mark.parametrize("name, ratios, t_max", [("map1", (7.5,), 700.0),
                                                 ("map2", (12.0, 6.0), 450.0)])
def test_svg_curves_and_spec_points_at_hand_values(written, name, ratios, t_max):
    (path,) = [p for p in written if p.name == f"{name}.svg"]
    root = ET.parse(path).getroot()
    ids = {g.get("id") for g in root.iter(f"{SVG}g")}
    assert f"envelope-{len(ratios) + 1}" not in ids
    points = {}
    for n in (1, 2, 3):
        marks = _markers(root, f"spec-{n}")
        assert len(marks) == 1  # one marker per specification point
        points[n] = marks[0]
    assert points[1][1] < points[3][1] < points[2][1]  # SVG y points down: spec 1 on top

    # Linear axes: SVG position is affine in (km/h, kN m). Fix the map with the hand values of
    # specs 1 and 2, then every other drawn element must land on its hand value.
    hand = {1: (20.0, R_W * force(*SPEC1) / 1e3), 2: (110.0, R_W * force(*SPEC2) / 1e3),
            3: (90.0, R_W * force(*SPEC3) / 1e3)}
    (x1, y1), (x2, y2) = points[1], points[2]
    sx = (x2 - x1) / (hand[2][0] - hand[1][0])
    sy = (y2 - y1) / (hand[2][1] - hand[1][1])

    def data(xy):
        return (hand[1][0] + (xy[0] - x1) / sx, hand[1][1] + (xy[1] - y1) / sy)

    assert data(points[3]) == pytest.approx(hand[3], abs=1e-3)
    w_max, p_max = 8000 * 2 * math.pi / 60, 200e3
    for k, i in enumerate(ratios, start=1):  # envelope: i T_max from 0, i P_max / w_max at top
        vert = _vertices(root, f"envelope-{k}")
        assert data(vert[0]) == pytest.approx((0.0, i * t_max / 1e3), abs=2e-3)
        v_top = w_max * R_W / i * 3.6
        assert data(vert[-1]) == pytest.approx((v_top, i * p_max / w_max / 1e3), abs=2e-3)
    for grade in (0, 5, 20):  # road load at standstill, and through its spec point
        vert = _vertices(root, f"road-load-{grade}")
        assert data(vert[0]) == pytest.approx((0.0, R_W * force(0.0, grade) / 1e3), abs=2e-3)
    for n, grade in ((1, 20), (2, 0), (3, 5)):
        vert = _vertices(root, f"road-load-{grade}")
        y_at = np.interp(points[n][0], vert[:, 0], vert[:, 1])
        assert y_at == pytest.approx(points[n][1], abs=0.05)  # the point lies on its curve
    hyper = np.array([data(xy) for xy in _vertices(root, "power-limit")])
    np.testing.assert_allclose(hyper[:, 1], p_max * R_W / (hyper[:, 0] / 3.6) / 1e3, rtol=1e-3)


def test_figures_are_deterministic(written, tmp_path):
    again = ms.figures(tmp_path)
    for a, b in zip(sorted(written), sorted(again)):
        assert a.name == b.name
        assert a.read_bytes() == b.read_bytes()
