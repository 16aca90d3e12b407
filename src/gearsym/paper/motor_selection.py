"""Motor selection of the paper's section 3.1 (its Table 2 and figures MAP1 and MAP2).

The three design specifications of Table 2 are steady-state operating points (acceleration 0)
that the motor, through the transmission ratio(s), must be able to hold:

1. extreme grade, 20 km/h at 20 % grade, < 1 min: sets the peak torque;
2. highway cruise, 110 km/h at 0 % grade, continuous: sets the speed limit (and the
   continuous power);
3. highway high grade, 90 km/h at 5 % grade, < 1 min: sets the peak power.

The road load of each point is the generated, SymPy-derived
``gearsym.generated.vehicle.road_load`` (paper Eq. forces), at the gross vehicle mass of
8500 kg (the paper uses the gross mass for the motor selection and the half-payload mass of
Table 1, 6500 kg in ``vehicles/paper.toml``, for the gearshift trajectories). Losses are not
modelled (the paper states no efficiency): motor power = wheel power.

Everything inside is SI (m/s, rad, rad/s, N m, W); km/h, grade in percent
(``100 tan(alpha)``), rpm and kW appear only at the edges (``PAPER_SPECS``, ``table2``, the
figures).

Selection rule (the paper does not state one; this is the rule that reproduces all its
published numbers, see ``select_motor``): torque rounded up to 50 N m, power rounded up to
50 kW, speed rounded up to 1000 rpm. For the two-speed design the paper keeps "the same power
and speed limit requirements" as the single-speed motor and only shortens the active length;
``requirements(..., frame=motor)`` expresses that. Motor volume scales with the active length,
hence with the peak torque at a fixed frame: ``volume_reduction``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import outputs
from ..generated import vehicle as vehicle_load
from ..numeric import types
from ..numeric.vehicle import Vehicle, load_vehicle
from ..units import KMH, KW, RPM
from .labels import annotate_clear

GROSS_MASS = 8500.0  # kg, the paper's gross vehicle mass used for the motor selection
SINGLE_SPEED = (7.5,)  # the paper's single fixed total reduction ratio
TWO_SPEED = (12.0, 6.0)  # the paper's two-speed total ratios i_1, i_2

TORQUE_STEP = 50.0  # N m
POWER_STEP = 50.0 * KW  # W
SPEED_STEP = 1000.0 * RPM  # rad/s


def grade_to_slope(percent: float) -> float:
    """Road slope alpha (rad) of a grade in percent (``100 tan(alpha)``)."""
    return math.atan(percent / 100.0)


def slope_to_grade(alpha: float) -> float:
    """Grade in percent of a road slope alpha (rad)."""
    return 100.0 * math.tan(alpha)


@dataclass(frozen=True)
class Spec:
    """A steady-state design point: speed ``v`` (m/s) on slope ``alpha`` (rad).

    ``gear`` is the gear a multi-speed transmission uses for it: ``"low"`` (the largest total
    ratio, first gear) or ``"high"`` (the smallest total ratio, top gear).
    """

    number: int
    name: str
    v: float
    alpha: float
    duration: str
    gear: str
    sets: str  # the motor limit this point sizes: "torque", "speed" or "power"

    @property
    def v_kmh(self) -> float:
        return self.v / KMH

    @property
    def grade(self) -> float:
        """Grade in percent."""
        return slope_to_grade(self.alpha)


#: Table 2 of the paper (speeds and grades converted here, at the edge).
PAPER_SPECS: tuple[Spec, ...] = (
    Spec(1, "extreme grade", 20 * KMH, grade_to_slope(20), "< 1 min", "low", "torque"),
    Spec(2, "highway, cruise speed", 110 * KMH, grade_to_slope(0), "continuous", "high",
         "speed"),
    Spec(3, "highway, high grade", 90 * KMH, grade_to_slope(5), "< 1 min", "high", "power"),
)


@dataclass(frozen=True)
class Motor(types.Motor):
    """The solver's motor limits (``P_max`` W, ``T_max`` N m, ``w_max`` rad/s) with what a
    motor map needs: the speed limit in rpm, the map outside it, edge units."""

    @property
    def n_max(self) -> float:
        """Speed limit in rpm."""
        return self.w_max / RPM

    def torque(self, w):
        """Available motor torque at motor speed ``w`` (rad/s): ``T_avail(|w|)``, the
        solver's ``min(T_max, P_max / w)``; NaN above ``w_max`` (outside the map)."""
        w = np.abs(np.asarray(w, dtype=float))
        t = np.where(w <= self.w_max * (1 + 1e-12), self.T_avail(w), np.nan)
        return float(t) if t.ndim == 0 else t

    def as_dict(self) -> dict:
        """Edge units: kW, N m, rpm."""
        return {"P_max_kW": round(self.P_max / KW, 9), "T_max_Nm": self.T_max,
                "n_max_rpm": round(self.n_max, 9)}


#: The motors published in the paper (allowed oracles for the tests).
PAPER_MOTOR_SINGLE = Motor(P_max=200 * KW, T_max=700.0, w_max=8000 * RPM)
PAPER_MOTOR_TWO = Motor(P_max=200 * KW, T_max=450.0, w_max=8000 * RPM)


def gross(vehicle: Vehicle | None = None, mass: float = GROSS_MASS) -> Vehicle:
    """The vehicle at the gross mass of the motor selection (paper: 8500 kg)."""
    return replace(vehicle if vehicle is not None else load_vehicle(), m=mass)


def ratio_for(spec: Spec, ratios: Sequence[float]) -> float:
    """Total ratio a spec is driven in: the largest for ``"low"``, the smallest for ``"high"``."""
    return max(ratios) if spec.gear == "low" else min(ratios)


def wheel_torque(vehicle: Vehicle, v, alpha):
    """Steady-state wheel torque T_v (N m): the generated road load at speed ``v`` (m/s)."""
    p = vehicle
    return vehicle_load.road_load(p.m, p.r_w, p.A_f, p.C_d, p.C_r, p.rho, p.g, alpha,
                                  v)["T_v"]


def _ceil(x: float, step: float) -> float:
    """``x`` rounded up to a multiple of ``step`` (a hair of tolerance for exact multiples)."""
    return math.ceil(x / step - 1e-9) * step


def select_motor(T_req: float, P_req: float, w_req: float,
                 frame: Motor | None = None) -> Motor:
    """The motor of the requirements, rounded up the way the paper's numbers are.

    Torque up to a multiple of 50 N m, power up to 50 kW, speed up to 1000 rpm. With the
    gross mass of 8500 kg this gives the paper's 700 N m (680 N m needed with 7.5) and 450 N m
    (425 N m needed with 12), 8000 rpm (7295 rpm needed with 7.5) and 200 kW (158 kW
    needed). A 10 kW power step would give 160 kW, so the paper's 200 kW is not a 10 kW
    rounding; 50 kW is the round step that reproduces it.

    ``frame``: a motor whose power and speed limits are kept as floors: the paper's two-speed
    motor keeps "the same power and speed limit requirements" as the single-speed one, with a
    shorter active length (less torque). Without it the two-speed requirement alone rounds to
    6000 rpm (5836 rpm needed in top gear 6), not the paper's 8000 rpm.
    """
    motor = Motor(P_max=_ceil(P_req, POWER_STEP), T_max=_ceil(T_req, TORQUE_STEP),
                  w_max=_ceil(w_req, SPEED_STEP))
    if frame is not None:
        motor = replace(motor, P_max=max(motor.P_max, frame.P_max),
                        w_max=max(motor.w_max, frame.w_max))
    return motor


def requirements(vehicle: Vehicle, ratios: tuple[float, ...],
                 specs: Sequence[Spec] = PAPER_SPECS, frame: Motor | None = None) -> dict:
    """Wheel and motor requirements of each spec, and the selected motor (SI throughout).

    ``vehicle`` should be at the gross mass (``gross()``); its motor fields are not used.
    ``ratios`` are the total (gear times final drive) reduction ratios, one for a single-speed
    transmission, ``(i_1, i_2)`` for a two-speed.

    For each spec, at steady speed (acceleration 0): wheel torque ``T_wheel`` = generated road
    load, wheel force ``T_wheel / r_w``, power ``P = T_wheel v / r_w``, and through its ratio
    ``i`` the motor torque ``T_wheel / i`` and speed ``w = i v / r_w``. With one ratio every
    spec uses it. With several, the extreme grade (spec 1, ``gear="low"``) is driven in first
    gear, the largest ratio, which sets the torque requirement; the highway specs (2 and 3,
    ``gear="high"``) in top gear, the smallest ratio, which sets the speed requirement (at
    the highest speed, spec 2) and carries the peak power (spec 3). Top gear is the only one
    that can reach highway speed under the speed limit (spec 2 in gear 12 would need
    11671 rpm), and first gear is the one that minimises the grade torque.

    Required motor: the largest torque, power and speed over the specs; ``motor`` is
    ``select_motor`` of these (``frame`` passed on). ``meets`` tells, per spec, whether the
    selected motor's map ``min(T_max, P_max / w)`` up to ``w_max`` holds the point.
    """
    rows = []
    for spec in specs:
        i = ratio_for(spec, ratios)
        T_wheel = float(wheel_torque(vehicle, spec.v, spec.alpha))
        w_wheel = spec.v / vehicle.r_w
        rows.append({
            "spec": spec,
            "ratio": i,
            "T_wheel": T_wheel,
            "F_wheel": T_wheel / vehicle.r_w,
            "P": T_wheel * w_wheel,
            "T_motor": T_wheel / i,
            "w_motor": i * w_wheel,
        })
    T_req = max(r["T_motor"] for r in rows)
    P_req = max(r["P"] for r in rows)
    w_req = max(r["w_motor"] for r in rows)
    motor = select_motor(T_req, P_req, w_req, frame)
    for r in rows:
        available = motor.torque(r["w_motor"])
        r["meets"] = bool(np.isfinite(available) and available >= r["T_motor"])
    return {
        "ratios": tuple(float(i) for i in ratios),
        "m": vehicle.m,
        "specs": rows,
        "T_req": T_req,
        "P_req": P_req,
        "w_req": w_req,
        "sets": {"torque": _argmax(rows, "T_motor"), "power": _argmax(rows, "P"),
                 "speed": _argmax(rows, "w_motor")},
        "motor": motor,
    }


def _argmax(rows: list[dict], key: str) -> int:
    return max(rows, key=lambda r: r[key])["spec"].number


def volume_ratio(small: Motor, large: Motor) -> float:
    """Volume of ``small`` over ``large`` at the same frame (diameter).

    The paper shrinks the motor by its active length (Goss et al. 2013); the torque of a
    machine of given diameter and electric/magnetic loading is proportional to its active
    length, so volume scales with the peak torque: 450/700 = 0.643.
    """
    return small.T_max / large.T_max


def volume_reduction(small: Motor, large: Motor) -> float:
    """Fraction by which ``small`` is volumetrically smaller: 1 - 450/700 = 0.357 (paper: 36 %)."""
    return 1.0 - volume_ratio(small, large)


def paper_designs(vehicle: Vehicle | None = None, mass: float = GROSS_MASS,
                  specs: Sequence[Spec] = PAPER_SPECS) -> tuple[dict, dict]:
    """Requirements of the single-speed (7.5) and of the two-speed (12, 6) designs.

    The two-speed motor keeps the single-speed motor's frame (power and speed limits), as in
    the paper.
    """
    v = gross(vehicle, mass)
    single = requirements(v, SINGLE_SPEED, specs)
    two = requirements(v, TWO_SPEED, specs, frame=single["motor"])
    return single, two


# ------------------------------------------------------------------ edge: table and figures
def _design_json(req: dict) -> dict:
    return {
        "ratios": list(req["ratios"]),
        "m_kg": req["m"],
        "specs": [{
            "spec": r["spec"].number,
            "name": r["spec"].name,
            "v_kmh": r["spec"].v_kmh,
            "grade_pct": r["spec"].grade,
            "duration": r["spec"].duration,
            "ratio": r["ratio"],
            "T_wheel_Nm": r["T_wheel"],
            "F_wheel_N": r["F_wheel"],
            "P_kW": r["P"] / KW,
            "T_motor_Nm": r["T_motor"],
            "n_motor_rpm": r["w_motor"] / RPM,
            "meets": r["meets"],
        } for r in req["specs"]],
        "required": {"T_max_Nm": req["T_req"], "P_max_kW": req["P_req"] / KW,
                     "n_max_rpm": req["w_req"] / RPM, "set_by_spec": dict(req["sets"])},
        "motor": req["motor"].as_dict(),
    }


def table2(vehicle: Vehicle | None = None, mass: float = GROSS_MASS,
           specs: Sequence[Spec] = PAPER_SPECS) -> dict:
    """The motor selection as a JSON-ready dict (edge units: km/h, %, N m, kW, rpm)."""
    single, two = paper_designs(vehicle, mass, specs)
    alone = requirements(gross(vehicle, mass), TWO_SPEED, specs)["motor"]
    return {
        "specs": [{"spec": s.number, "name": s.name, "v_kmh": s.v_kmh, "grade_pct": s.grade,
                   "duration": s.duration, "gear": s.gear, "sets": s.sets} for s in specs],
        "rounding": {"torque_Nm": TORQUE_STEP, "power_kW": POWER_STEP / KW,
                     "speed_rpm": SPEED_STEP / RPM},
        "single_speed": _design_json(single),
        "two_speed": _design_json(two),
        "two_speed_without_frame": alone.as_dict(),
        "volume_ratio": volume_ratio(two["motor"], single["motor"]),
        "volume_reduction_pct": 100.0 * volume_reduction(two["motor"], single["motor"]),
        "paper": {"single_speed": PAPER_MOTOR_SINGLE.as_dict(),
                  "two_speed": PAPER_MOTOR_TWO.as_dict(), "volume_reduction_pct": 36.0},
    }


GRADES = (0.0, 5.0, 20.0)  # %, road-load curves drawn on the maps


def plot_motor_map(vehicle: Vehicle, ratios: Sequence[float], motor: Motor,
                   specs: Sequence[Spec] = PAPER_SPECS, ax=None):
    """Vehicle capacity: wheel torque (kN m) against vehicle speed (km/h) (paper MAP1, MAP2).

    Per ratio ``i`` the envelope ``i min(T_max, P_max / w)``, ``w = i v / r_w``, up to
    ``w_max``; the peak-power hyperbola at the wheel; road-load curves at 0, 5 and 20 % grade
    (generated road load, the vehicle's mass); the spec points as markers. Artists carry SVG
    ids: ``envelope-<k>`` (k = 1 for the largest ratio), ``power-limit``, ``road-load-<grade>``,
    ``spec-<n>``, ``spec-label-<n>``. The legend sits right of the axes and each spec label
    where no curve crosses it (:func:`.labels.annotate_clear`). Returns ``ax`` (a new
    figure's if ``None``).
    """
    if ax is None:
        from matplotlib.figure import Figure
        ax = Figure(figsize=(7.6, 4.8)).add_subplot()
    ratios = sorted(ratios, reverse=True)
    v_top = motor.w_max * vehicle.r_w / min(ratios)
    v_end = 1.05 * max(v_top, max(s.v for s in specs))
    for k, i in enumerate(ratios, start=1):
        v = np.linspace(0.0, motor.w_max * vehicle.r_w / i, 400)
        T = i * motor.torque(i * v / vehicle.r_w)
        label = f"gear {k}, i = {i:g}" if len(ratios) > 1 else f"i = {i:g}"
        ax.plot(v / KMH, T / 1e3, lw=2, label=label, gid=f"envelope-{k}")
    v = np.linspace(0.2 * v_end, v_end, 300)
    ax.plot(v / KMH, motor.P_max * vehicle.r_w / v / 1e3, ls=":", color="0.4", lw=1,
            label=f"{motor.P_max / KW:.0f} kW at the wheel", gid="power-limit")
    v = np.linspace(0.0, v_end, 300)
    T_top = max(i * motor.T_max for i in ratios)
    for grade in GRADES:
        T = wheel_torque(vehicle, v, grade_to_slope(grade))
        T_top = max(T_top, float(T[-1]))
        ax.plot(v / KMH, T / 1e3, ls="--", lw=1, color="0.2",
                gid=f"road-load-{grade:g}")
        ax.annotate(f"{grade:g} %", (v[-1] / KMH, T[-1] / 1e3), xytext=(3, 0),
                    textcoords="offset points", va="center", fontsize=8)
    points = []
    for s in specs:
        T = float(wheel_torque(vehicle, s.v, s.alpha))
        P = T * s.v / vehicle.r_w
        ax.plot([s.v_kmh], [T / 1e3], ls="none", marker="o", ms=7, color="C3",
                markeredgecolor="k", gid=f"spec-{s.number}",
                label="design specifications" if s is specs[0] else None)
        points.append((f"{s.number}: {s.v_kmh:g} km/h, {s.grade:g} %, {P / KW:.0f} kW",
                       (s.v_kmh, T / 1e3), ax.lines[-1], s.number))
    ax.set_xlim(0.0, 1.12 * v_end / KMH)
    ax.set_ylim(0.0, 1.1 * T_top / 1e3)
    ax.set_xlabel("vehicle speed (km/h)")
    ax.set_ylabel("wheel torque (kN m)")
    ax.set_title(f"{motor.P_max / KW:.0f} kW, {motor.T_max:.0f} N m, {motor.n_max:.0f} rpm; "
                 f"m = {vehicle.m:.0f} kg", fontsize=10)
    ax.grid(True, lw=0.3)
    # The legend outside the curves, the spec labels where no curve passes through them.
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)
    ax.figure.tight_layout()
    for text, xy, marker, number in points:
        annotate_clear(ax, text, xy, skip=(marker,), fontsize=8, gid=f"spec-label-{number}",
                       bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none",
                             "alpha": 0.8})
    return ax


#: Deterministic output: fixed SVG ids, no dates or software stamps.
_RC = {"svg.hashsalt": "gearsym-motor-selection", "svg.fonttype": "path", "path.simplify": False}
_METADATA = {"svg": {"Date": None, "Creator": None},
             "png": {"Software": None}}


def figures(out_dir: str | Path, vehicle: Vehicle | None = None,
            mass: float = GROSS_MASS) -> list[Path]:
    """Write MAP1 (single ratio 7.5) and MAP2 (ratios 12 and 6) as PNG and SVG.

    Files ``map1.png``, ``map1.svg``, ``map2.png``, ``map2.svg`` in ``out_dir`` (created);
    the motors are those selected by ``paper_designs``. Byte-for-byte reproducible for a
    given matplotlib version (Agg canvas, fixed SVG hash salt, no date metadata).
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    v = gross(vehicle, mass)
    single, two = paper_designs(vehicle, mass)
    paths = []
    with matplotlib.rc_context(_RC):
        for name, req in (("map1", single), ("map2", two)):
            fig = Figure(figsize=(7.6, 4.8))
            FigureCanvasAgg(fig)
            ax = fig.add_subplot()
            plot_motor_map(v, req["ratios"], req["motor"], PAPER_SPECS, ax)
            fig.tight_layout()
            for ext in ("png", "svg"):
                path = out / f"{name}.{ext}"
                outputs.save_figure(fig, path, dpi=150, metadata=_METADATA[ext])
                paths.append(path)
    return paths
