"""Phase-wise gearshift trajectories with the no-jerk conditions imposed on the output
(paper section 3.2): the inverse dynamics of a shift, phase by phase.

Each phase prescribes two of ``w_in'``, ``T_m``, ``T_A``, ``T_B`` (and the output follows
Definition 1); the generated C-form residuals (``gearsym.generated.cform.residuals``) are then
solved for the other two at every instant. Speed and inertia phases at the motor limit are
integrated with ``solve_ivp``. Wherever the motor would have to exceed its limit, or an element
carry torque against its slip, the sample is marked ``saturated``: the trajectory is infeasible
there and a real shift would jerk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from ..errors import GearsymError
from ..generated import cform
from .adapters import call
from .check import theorem_for
from .regen import UPSHIFT_INERTIA, inertia_law
from .theorem2 import (
    delta_s,
    integrate,
    rate_limited,
    released_at,
    speed_phase,
    theorem2_model,
    theorem2_search,
)
from .theorem3 import held_torque_law, theorem3_batch
from .types import DEFAULT_DTDT_MAX, DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift
from .vertex_law import applies as vertex_applies
from .vertex_law import pick, vertex_law

DT = 1e-3  # s, sampling of the trajectories
PRE = 0.05  # s in gear A before the shift starts (the paper's figures)
POST = 0.05  # s in gear B after it ends
#: Theorem 2's witness: the transfer starts this share of the way from the smallest
#: sufficient Delta_M to the largest reachable one
VERDICT_MARGIN = 0.1
#: s, the longest inertia phase of a downshift (Theorem 3 and the braking shift look 60 s)
SYNC_HORIZON = 60.0
#: s, half the approach from the wait at the motor speed limit to the falling gear-B speed
APPROACH = 0.1
#: Before a wait at the motor speed limit the witness's inertia phase runs this share below
#: T_avail at the wait's speed (``_below_limit``); the wait absorbs the later arrival at n_max
WAIT_TORQUE_MARGIN = 0.01
#: The witness waits this share below n_max (the verdicts at theorem3.HOLD_MARGIN): the
#: replay reaches the wait with the inertia phase's open-loop speed error (up to 3e-4 of
#: n_max measured), which the wait (w_in' = 0) keeps
WAIT_SPEED_MARGIN = 1e-3
#: Theorem 3's release of the off-going element (``_release``) runs at this share of
#: dTdt_max: the witness samples its straight ramp exactly, the margin is the replay's
RELEASE_RATE = 0.99
#: Theorem 2's transfer held at the motor speed limit, and in a coupled model the motor
#: torque's ramp down to the hold before it (``_held_transfer``)
HELD_TRANSFER = "torque at speed limit"
RAMP_TO_LIMIT = "torque to speed limit"
#: Theorem 3's approach onto gear-B speed (``_smooth_approach``) has this many samples at
#: least: the replay interpolates the witness linearly, and the approach's Hermite bends the
#: motor torque within a few ms (sampled at 1 ms, the replay's input ran 0.1-0.3 rad/s off
#: the plan by the approach's end, and the on-coming element locked late)
APPROACH_STEPS = 48


@dataclass
class Trajectory:
    """Time series of one gearshift (SI): speeds rad/s, torques N m, power W."""

    name: str
    caption: str
    arch: str
    shift: str
    t: np.ndarray
    phase: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    T_m: np.ndarray
    T_A: np.ndarray
    T_B: np.ndarray
    T_avail: np.ndarray
    T_o: float
    r_A: float
    r_B: float
    saturated: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def P_m(self) -> np.ndarray:
        return self.T_m * self.w_in

    def summary(self) -> dict:
        """Peak figures, the saturated time and the trajectory's own info (SI)."""
        return {"architecture": self.arch, "shift": self.shift,
                "duration_s": float(self.t[-1]),
                "peak_motor_power_W": float(np.max(self.P_m)),
                "peak_motor_torque_Nm": float(np.max(np.abs(self.T_m))),
                "peak_T_A_Nm": float(np.max(np.abs(self.T_A))),
                "peak_T_B_Nm": float(np.max(np.abs(self.T_B))),
                "saturated_s": float(np.sum(self.saturated) * DT),
                "feasible": bool(not self.saturated.any()),
                "shift_start_s": PRE,  # t_s runs from PRE s before the shift, in gear A
                **self.info}

    def figure(self, title: str | None = None):
        """Motor torque, element torques, speeds and power against time (a matplotlib
        figure, the paper's T01-T07 style; needs ``gearsym[plots]``)."""
        from ..paper import plots

        return plots.trajectory_figure(self, title=title)

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns, SI. ``t_s`` starts :data:`PRE` s before the shift (in gear A, as
        the paper's figures); ``t_shift_s`` counts from the shift's start."""
        return {"t_s": self.t, "phase": self.phase, "w_in_rad_s": self.w_in,
                "w_out_rad_s": self.w_out, "T_m_Nm": self.T_m, "T_A_Nm": self.T_A,
                "T_B_Nm": self.T_B, "P_m_W": self.P_m, "T_avail_Nm": self.T_avail,
                "T_o_Nm": np.full_like(self.t, self.T_o), "saturated": self.saturated,
                # time since the shift started: t_s starts PRE s earlier, in gear A
                "t_shift_s": self.t - PRE}


def solve_phase(sh: Shift, sc: Scenario, known: dict[str, np.ndarray],
                unknowns: tuple[str, str]) -> dict[str, np.ndarray]:
    """Solve the C-form residuals for two unknowns, pointwise over arrays of ``known``; the
    residuals are affine in the state, with exact gains from SymPy (``residuals_affine``)."""
    state = {"T_o": sc.T_o, "dw_out": sc.a_out, **known}
    g = call(cform.residuals_affine, sh.consts)
    r0 = {eq: g[eq] + sum(g[f"{eq}/{v}"] * x for v, x in state.items() if v not in unknowns)
          for eq in ("input", "output")}
    (a11, a21), (a12, a22) = ((g[f"input/{u}"], g[f"output/{u}"]) for u in unknowns)
    b1, b2 = -r0["input"], -r0["output"]
    det = a11 * a22 - a12 * a21
    return {unknowns[0]: (b1 * a22 - a12 * b2) / det, unknowns[1]: (a11 * b2 - a21 * b1) / det}


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x), 6 * x * (1 - x)


class _Builder:
    """Collects phases into one trajectory."""

    def __init__(self, sh: Shift, sc: Scenario, motor: Motor):
        self.sh, self.sc, self.motor = sh, sc, motor
        self.parts: list[dict] = []
        self.t = 0.0

    def w_out(self, t):
        # The shift itself starts at t = PRE, at the scenario's state (as check's theorems).
        return self.sc.w_out0 + self.sc.a_out * (np.asarray(t) - PRE)

    def add(self, phase: str, t, w_in, T_m, T_A, T_B):
        t = np.asarray(t, dtype=float)
        self.parts.append({"phase": np.full(t.shape, phase, dtype=object), "t": t,
                           "w_in": np.broadcast_to(w_in, t.shape).astype(float),
                           "T_m": np.broadcast_to(T_m, t.shape).astype(float),
                           "T_A": np.broadcast_to(T_A, t.shape).astype(float),
                           "T_B": np.broadcast_to(T_B, t.shape).astype(float)})
        self.t = float(t[-1]) if t.size else self.t

    def grid(self, duration: float, step: float = DT) -> np.ndarray:
        n = max(2, int(round(duration / step)) + 1)
        return np.linspace(self.t, self.t + duration, n)[1:] if self.parts else np.linspace(
            self.t, self.t + duration, n)

    def in_gear(self, phase: str, gear: str, duration: float):
        """Stuck in gear A or B: the no-jerk steady torques."""
        t = self.grid(duration)
        r = self.sh.consts["r_A" if gear == "A" else "r_B"]
        other = "T_B" if gear == "A" else "T_A"
        mine = "T_A" if gear == "A" else "T_B"
        s = solve_phase(self.sh, self.sc, {"w_in": r * self.w_out(t), "dw_in": r * self.sc.a_out,
                                           "w_out": self.w_out(t), other: 0.0}, ("T_m", mine))
        self.add(phase, t, r * self.w_out(t), s["T_m"], s.get("T_A", 0.0), s.get("T_B", 0.0))

    def torque_phase_at(self, gear: str, duration: float, ramp: str):
        """Torque transfer with the input held at gear-A (or B) speed; ``ramp`` is the element
        whose torque is prescribed: 'B' rises smoothly to its gear-B value, 'A' falls to 0."""
        t = self.grid(duration)
        r = self.sh.consts["r_A" if gear == "A" else "r_B"]
        s_, _ = _smoothstep((t - t[0] + (t[1] - t[0])) / duration)
        known = {"w_in": r * self.w_out(t), "dw_in": r * self.sc.a_out, "w_out": self.w_out(t)}
        if ramp == "B":
            end = solve_phase(self.sh, self.sc, {**known, "T_A": 0.0}, ("T_m", "T_B"))["T_B"]
            T_B = s_ * end
            sol = solve_phase(self.sh, self.sc, {**known, "T_B": T_B}, ("T_m", "T_A"))
            self.add("torque", t, known["w_in"], sol["T_m"], sol["T_A"], T_B)
        else:
            T_A0 = self.parts[-1]["T_A"][-1]
            T_A = T_A0 * (1 - s_)
            sol = solve_phase(self.sh, self.sc, {**known, "T_A": T_A}, ("T_m", "T_B"))
            self.add("torque", t, known["w_in"], sol["T_m"], T_A, sol["T_B"])

    def inertia_to(self, gear: str, duration: float, released: str, T_m_of=None,
                   start_slope_max: float = np.inf, step: float = DT):
        """Bring the input smoothly to gear speed (Hermite blend, matching the start slope,
        or at most ``start_slope_max``: the motor torque then steps at the phase's start);
        the released element carries 0 and the other is modulated for no jerk; sampled every
        ``step`` s. With ``T_m_of(t, w)`` the motor torque is that and both elements are
        modulated (the early on-coming approach, :func:`_tie_up_approach`)."""
        t = self.grid(duration, step)
        r = self.sh.consts["r_A" if gear == "A" else "r_B"]
        last = self.parts[-1]
        t0, w0 = last["t"][-1], last["w_in"][-1]
        if len(last["t"]) >= 2:
            dw0 = (last["w_in"][-1] - last["w_in"][-2]) / (last["t"][-1] - last["t"][-2])
        else:  # a phase of one sample (a transfer shorter than DT): across the phases
            ts = np.concatenate([p["t"] for p in self.parts[-2:]])
            ws = np.concatenate([p["w_in"] for p in self.parts[-2:]])
            dw0 = (ws[-1] - ws[-2]) / (ts[-1] - ts[-2]) if ts[-1] > ts[-2] else 0.0
        free = "T_B" if released == "A" else "T_A"
        if abs(last[f"T_{released}"][-1]) <= 1e-9 * (1 + abs(last["T_m"][-1])):
            # the slope the last motor torque gives with the released element at 0 (exact;
            # a difference of the last two samples is not, after a transfer of a few ms),
            # so that the motor torque is continuous at the phase's start
            dw0 = float(solve_phase(self.sh, self.sc, {
                "w_in": w0, "w_out": self.w_out(t0), "T_m": last["T_m"][-1],
                f"T_{released}": 0.0}, ("dw_in", free))["dw_in"])
        dw0 = min(dw0, start_slope_max)
        x = (t - t0) / duration
        # cubic Hermite: w(0) = w0, w'(0) = dw0, w(1) = target, w'(1) = target slope
        w1, dw1 = r * self.w_out(t0 + duration), r * self.sc.a_out
        h00, h10, h01, h11 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x, -2 * x**3 + 3 * x**2, \
            x**3 - x**2
        d00, d10, d01, d11 = 6 * x**2 - 6 * x, 3 * x**2 - 4 * x + 1, -6 * x**2 + 6 * x, \
            3 * x**2 - 2 * x
        w = h00 * w0 + h10 * duration * dw0 + h01 * w1 + h11 * duration * dw1
        dw = (d00 * w0 + d01 * w1) / duration + d10 * dw0 + d11 * dw1
        known = {"w_in": w, "dw_in": dw, "w_out": self.w_out(t)}
        if T_m_of is not None:
            T_m = np.array([T_m_of(ti, wi) for ti, wi in zip(t, w)])
            sol = solve_phase(self.sh, self.sc, {**known, "T_m": T_m}, ("T_A", "T_B"))
            self.add("inertia", t, w, T_m, sol["T_A"], sol["T_B"])
            return
        sol = solve_phase(self.sh, self.sc, {**known, f"T_{released}": 0.0}, ("T_m", free))
        zero = np.zeros_like(t)
        self.add("inertia", t, w, sol["T_m"], sol.get("T_A", zero), sol.get("T_B", zero))

    def inertia_within_limits(self, gear: str, released: str, duration: float = 0.2,
                              longest: float = 1.0):
        """``inertia_to`` with the shortest duration (in steps of 50 ms from ``duration``)
        whose motor torque stays within the motor limit: the inertia phase is not what limits
        a no-jerk shift, so it is made as long as it needs (the paper, on Fig. T01)."""
        while True:
            self.inertia_to(gear, duration, released)
            part = self.parts[-1]
            ok = np.all(np.abs(part["T_m"]) <= self.motor.T_avail(np.abs(part["w_in"])) + 1e-9)
            if ok or duration >= longest - 1e-12:
                return
            self.parts.pop()
            self.t = float(self.parts[-1]["t"][-1])
            duration += 0.05

    def hold_speed(self, phase: str, w_in: float, duration: float, released: str,
                   T_m_of=None):
        """The input held at the constant speed ``w_in`` (w_in' = 0), the released element
        at 0 and the other modulated for no jerk: the wait at the motor speed limit. With
        ``T_m_of`` as for :meth:`inertia_to`."""
        t = self.grid(duration)
        free = "T_B" if released == "A" else "T_A"
        if T_m_of is not None:
            T_m = np.array([T_m_of(ti, w_in) for ti in t])
            sol = solve_phase(self.sh, self.sc, {"w_in": w_in, "dw_in": 0.0, "T_m": T_m,
                                                 "w_out": self.w_out(t)}, ("T_A", "T_B"))
            self.add(phase, t, w_in, T_m, sol["T_A"], sol["T_B"])
            return
        sol = solve_phase(self.sh, self.sc, {"w_in": w_in, "dw_in": 0.0, "w_out": self.w_out(t),
                                             f"T_{released}": 0.0}, ("T_m", free))
        zero = np.zeros_like(t)
        self.add(phase, t, w_in, sol["T_m"], sol.get("T_A", zero), sol.get("T_B", zero))

    def integrate(self, phase: str, t_end_rel: float, T_m_of, known_of, free: str,
                  stop=None):
        """Integrate w_in' under a motor torque law, the prescribed element torque(s) given by
        ``known_of(t, w)``; returns after ``t_end_rel`` or the ``stop`` event."""
        t0 = self.t

        def rhs(t, y):
            s = solve_phase(self.sh, self.sc, {"w_in": y[0], "w_out": self.w_out(t),
                                               "T_m": T_m_of(t, y[0]), **known_of(t, y[0])},
                            ("dw_in", free))
            return [s["dw_in"]]

        w0 = self.parts[-1]["w_in"][-1]
        events = []
        if stop is not None:
            stop.terminal = True
            events = [stop]
        sol = integrate("trajectory phase", rhs, (t0, t0 + t_end_rel), [w0],
                        events=events or None, dense_output=True, rtol=1e-9, atol=1e-9,
                        max_step=5e-3)
        t_end = float(sol.t[-1])
        n = max(9, int(round((t_end - t0) / DT)) + 1)  # a phase of a few ms: 8 steps
        t = np.linspace(t0, t_end, n)[1:]
        w = sol.sol(t)[0]
        T_m = np.array([T_m_of(ti, wi) for ti, wi in zip(t, w)])
        known = {k: np.array([known_of(ti, wi)[k] for ti, wi in zip(t, w)])
                 for k in known_of(t0, w0)}
        s = solve_phase(self.sh, self.sc, {"w_in": w, "w_out": self.w_out(t), "T_m": T_m,
                                           **known}, ("dw_in", free))
        T_A = known.get("T_A", s.get("T_A"))
        T_B = known.get("T_B", s.get("T_B"))
        self.add(phase, t, w, T_m, T_A, T_B)

    def build(self, name: str, caption: str, info: dict) -> Trajectory:
        cat = {k: np.concatenate([p[k] for p in self.parts]) for k in self.parts[0]}
        w_out = self.w_out(cat["t"])
        T_avail = np.asarray(self.motor.T_avail(np.abs(cat["w_in"])))
        k_A, k_B = self.sh.consts["k_A"], self.sh.consts["k_B"]
        slip_A = k_A * (cat["w_in"] - self.sh.consts["r_A"] * w_out)
        slip_B = k_B * (cat["w_in"] - self.sh.consts["r_B"] * w_out)
        tol = 1e-6 * (1 + np.abs(cat["T_m"]))
        sat = (np.abs(cat["T_m"]) > T_avail + tol) | (cat["w_in"] > self.motor.w_max)
        for T, slip, kind in ((cat["T_A"], slip_A, self.sh.off_kind),
                              (cat["T_B"], slip_B, self.sh.on_kind)):
            slipping = np.abs(slip) > 1e-6 * (1 + np.abs(cat["w_in"]))
            against = slipping & (T * slip < -1e-6 * (1 + np.abs(T)))
            one_way = kind.startswith("one-way") & ((T < -1e-6) | (slipping & (np.abs(T) > 1e-6)))
            sat = sat | against | one_way
        return Trajectory(name, caption, self.sh.arch, self.sh.name, cat["t"], cat["phase"],
                          cat["w_in"], w_out, cat["T_m"], cat["T_A"], cat["T_B"], T_avail,
                          self.sc.T_o, self.sh.consts["r_A"], self.sh.consts["r_B"], sat, info)


# ------------------------------------------------------------------ strategies
def one_way_upshift(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
                    t_end: float = 0.50, name: str = "T01", caption: str = "",
                    within_limits: bool = False) -> Trajectory:
    """Theorem 1's only trajectory (Fig. T01): torque phase at gear-A speed with the on-coming
    torque rising smoothly to its gear-B value, then the inertia phase to gear-B speed."""
    b = _Builder(sh, sc, motor)
    b.in_gear("gear A", "A", PRE)
    b.torque_phase_at("A", t_tr, ramp="B")
    if within_limits:  # check's witness: the inertia phase as long as the motor needs
        b.inertia_within_limits("B", "A", t_end - PRE - t_tr)
    else:
        b.inertia_to("B", t_end - PRE - t_tr, released="A")  # the paper's timeline: 0.5 s
    b.in_gear("gear B", "B", POST)
    return b.build(name, caption, {"strategy": "torque phase, then inertia phase",
                                   "transfer_time_s": t_tr})


def friction_upshift(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
                     dTdt_max: float = DEFAULT_DTDT_MAX, delta_m: float | None = None,
                     inertia: float = 0.2, name: str = "T02", caption: str = "",
                     profile: str = "linear", start: str = "midway") -> Trajectory:
    """Theorem 2's strategy (Figs. T02, Trajectory): speed phase at the motor limit to
    Delta_M, torque transfer with T_A falling to 0, inertia phase to gear B. ``profile``
    ``"linear"`` (the paper's figures): T_A ramped linearly over t_tr; ``"rate-limited"``
    (``check``'s default): over the duration of the rate-limited transfer from that start
    (:func:`.theorem2.rate_limited`; its average rate, exact where the rate is constant).
    ``start``: where the transfer starts without ``delta_m``: ``"midway"`` (the paper's
    figures) between the smallest sufficient Delta_M and the largest reachable, or
    ``"verdict"`` (``check``'s witness) just past the smallest sufficient one, the verdict's
    own transfer (with a margin of :data:`VERDICT_MARGIN` of that range, so that the
    off-going element does not end its transfer exactly at lock, Delta_S = 0), or
    ``"smallest"``, at it. Where the speed phase releases the off-going element (a coupled
    model: its torque, following the motor's, falls to zero) the witness's transfer is that
    release itself, with the on-coming torque held at 0 (``"verdict"`` and ``"smallest"``)."""
    m = theorem2_model(sh, sc, motor, dTdt_max)
    dm_max, required, _, _, stop = theorem2_search(m, t_tr, profile=profile)
    if delta_m is None:
        share = {"midway": 0.5, "verdict": VERDICT_MARGIN, "smallest": 0.0}[start]
        delta_m = dm_max if required is None else required + share * (dm_max - required)
        if required is not None and delta_s(m, delta_m, t_tr, profile)[1] < 0:  # not monotone
            delta_m = required
        if stop == "released" and start != "midway":
            # a transfer started while the motor still ramps would need the on-coming torque
            # against its slip to keep T_A falling within dTdt_max; the release needs none
            delta_m = dm_max
    delta_m = min(delta_m, dm_max)
    b = _Builder(sh, sc, motor)
    b.in_gear("gear A", "A", PRE)
    t_s0 = b.t
    r_A = sh.consts["r_A"]

    duration = speed_phase(m, delta_m)[0] if delta_m > 0 else 0.0
    if duration > 0:
        _speed_phase(b, m, t_s0, duration)
    t1 = b.t
    released = duration > 0 and released_at(m.held_torque(t1 - t_s0, b.parts[-1]["w_in"][-1]),
                                            motor)
    # released in the speed phase (T_A = 0, T_B still 0): the transfer is done
    d_tr = 0.0 if released else _transfer(b, m, t_s0, t_tr, profile)
    end = b.parts[-1]
    delta_end = end["w_in"][-1] - r_A * b.w_out(end["t"][-1])
    _inertia_into_gear_b(b, inertia, dTdt_max)
    b.in_gear("gear B", "B", POST)
    return b.build(name, caption, {"strategy": "speed phase, torque phase, inertia phase",
                                   "delta_m_rad_s": delta_m, "delta_m_max_rad_s": dm_max,
                                   "delta_s_rad_s": float(delta_end),
                                   "speed_phase_s": t1 - t_s0, "transfer_time_s": t_tr,
                                   "transfer_profile": profile, "transfer_duration_s": d_tr,
                                   "motor_ramp_rate_Nm_s": m.ramp_rate})


def _transfer(b: _Builder, m, t_s0: float, t_tr: float, profile: str) -> float:
    """Theorem 2's torque transfer from the builder's last sample, T_A falling to 0 (the
    rate-limited path, or linear over t_tr); returns its duration."""
    t1, T_A1, w1 = b.t, b.parts[-1]["T_A"][-1], b.parts[-1]["w_in"][-1]
    d_tr = t_tr
    if profile == "rate-limited":
        d_tr = rate_limited(m, t1 - t_s0, w1, t_tr)[2]
        if not 1e-9 < d_tr <= t_tr:  # no admissible transfer fits (or degenerate): the window
            d_tr = t_tr

    def ramp(t):
        return T_A1 * max(0.0, 1 - (t - t1) / d_tr)
    if profile == "rate-limited" and 1e-9 < d_tr <= t_tr:
        # the transfer's own T_A(t), each element at most at dTdt_max (a straight line over
        # its duration is its average rate only, and exceeds the limit where the rate varies)
        tk, uk = rate_limited_path(m, t1 - t_s0, w1)
        d_tr = float(tk[-1] - tk[0])

        def ramp(t):  # noqa: F811 (the rate-limited path replaces the straight line)
            return float(np.interp(t - t_s0, tk, uk))
    return _held_transfer(b, m, t_s0, d_tr, ramp, profile == "rate-limited")


def _inertia_into_gear_b(b: _Builder, duration: float, dTdt_max: float,
                         longest: float = 1.0, shorter: float = 0.8) -> None:
    """Theorem 2's inertia phase, a Hermite (:meth:`_Builder.inertia_to`) that keeps the motor
    within its limits through it and through gear B's hold after it, the on-coming torque
    within ``dTdt_max``: the shortest of ``duration``, + 50 ms, ... up to ``longest``; where
    none fits, the longest of ``shorter`` times ``duration``, ``shorter`` times that, ... down
    to 4 ms (gear B's motor torque rises with the output speed: the 8HP's 1:2 at 10 km/h,
    70 % needs 449.9 N m at the verdict's lock, 0.039 s, T_max at 0.140 s and 451 N m at 1 s;
    the verdict's own inertia phase, :mod:`.inertia_b`, the fastest within the rate limit,
    is shorter still); where none fits either, the same with the input's start slope at most
    0 (a transfer that ends just below w_max still speeding up: dct 1:2 at 75.1 km/h,
    0.1 m/s^2, where the Hermite from its slope rose 4.8 rad/s over w_max). Where nothing
    fits, :meth:`_Builder.inertia_within_limits`, as before."""
    def fits() -> bool:
        b.in_gear("gear B", "B", POST)
        hold = b.parts.pop()
        part = b.parts[-1]
        b.t = float(part["t"][-1])
        T_m, w = np.concatenate([part["T_m"], hold["T_m"]]), np.concatenate(
            [part["w_in"], hold["w_in"]])
        t, T_B = np.concatenate([b.parts[-2]["t"][-1:], part["t"]]), np.concatenate(
            [b.parts[-2]["T_B"][-1:], part["T_B"]])
        rate = np.abs(np.diff(T_B) / np.diff(t))
        return bool(np.all(np.abs(T_m) <= b.motor.T_avail(np.abs(w)) + 1e-9)
                    and np.all(w <= b.motor.w_max)
                    and (b.sh.on_kind.startswith("one-way") or rate.max() <= dTdt_max))

    up = list(np.arange(duration, longest + 1e-12, 0.05))
    down = list(duration * shorter ** np.arange(1, 1 + int(np.log(4 * DT / duration)
                                                           / np.log(shorter))))
    for slope in (np.inf, 0.0):
        for d in up + down:
            b.inertia_to("B", float(d), "A", start_slope_max=slope)
            if fits():
                return
            b.parts.pop()
            b.t = float(b.parts[-1]["t"][-1])
    b.inertia_within_limits("B", "A", duration, longest)


def _held_transfer(b: _Builder, m, t_s0: float, d_tr: float, T_A_of,
                   rate_limited: bool = False) -> float:
    """The torque transfer with off-going torque ``T_A_of(t)``, the motor at its limit and,
    as the verdict's (:meth:`.theorem2.Theorem2Model.dw_held`), held at its speed limit
    (w_in' = 0, the motor torque below T_avail) while the limit torque would raise the speed
    further; returns its duration. Without the hold the input ran 14 rad/s over w_max in
    10 ms (random topology 2's 1:2 at 30 km/h, 10 %).

    Where the hold starts the motor torque drops. In a coupled model the on-coming torque
    follows it (dT_B/dT_m of the transfer), so the drop is a ramp at RELEASE_RATE dTdt_max /
    |dT_B/dT_m| with T_A paused, started early enough that the input, still gaining speed
    through the ramp, stops just below w_max: the rest of the transfer runs that ramp's
    duration later (the time it costs, a fraction of a millisecond), and ``rate_limited``,
    T_A falls from there at the held transfer's own rate (``Batch.fall``: the path of the
    verdict was still at the free one's there). The ramp is the phase :data:`RAMP_TO_LIMIT`,
    the hold :data:`HELD_TRANSFER`, so that the motor torque's step or kinks are boundaries
    of the witness (one inside a phase is smeared over a sample interval: the replay's input
    fell 0.7 rad/s behind the plan at the step, and ran 0.3 rad/s over w_max past the
    ramp's end)."""
    t1, w_lim = b.t, m.motor.w_max * (1 - 1e-8)
    g = m.transfer[1]  # w_in' gains in (w_in, w_out, T_m, T_A)
    gain = abs(m.batch.bg[2])  # dT_B/dT_m of the transfer
    rho = math.inf if gain < 1e-12 else RELEASE_RATE * m.dTdt_max / gain

    def limit(t, w):
        return m.T_m(t - t_s0, w)

    def free(t, w, T_A):
        return m.dw_transfer(t - t_s0, w, T_A)

    def gained(dw):  # what the input still gains while the motor torque ramps to hold it
        return 0.0 if math.isinf(rho) else 1.1 * max(dw, 0.0) ** 2 / (2 * abs(g[2]) * rho)

    def near(t, y):
        return y[0] - w_lim + gained(free(t, y[0], T_A_of(t)))
    near.direction = 1

    if near(t1, [b.parts[-1]["w_in"][-1]]) < 0:
        b.integrate("torque", d_tr, limit, lambda t, w: {"T_A": T_A_of(t)}, "T_B", stop=near)
        if b.t >= t1 + d_tr - 1e-12:
            return d_tr
    t_r, T_r, T_Ar = b.t, b.parts[-1]["T_m"][-1], T_A_of(b.t)
    if math.isfinite(rho) and free(t_r, b.parts[-1]["w_in"][-1], T_Ar) > 0:
        def ramp(t, w):
            return T_r - rho * (t - t_r)

        def stopped(t, y):
            return free(t, y[0], T_Ar) + g[2] * (ramp(t, y[0]) - limit(t, y[0]))
        stopped.direction = -1
        b.integrate(RAMP_TO_LIMIT, (T_r + m.motor.T_max) / rho, ramp,
                    lambda t, w: {"T_A": T_Ar}, "T_B", stop=stopped)
    lag, w_h = b.t - t_r, float(b.parts[-1]["w_in"][-1])
    end = t1 + d_tr + lag

    def T_A_late(t):
        return T_A_of(t - lag)

    if rate_limited and lag > 0:
        t_h, sign = b.t, math.copysign(1.0, T_Ar)
        fall = float(m.batch.take(np.zeros(1, dtype=np.int64)).fall(
            None, np.array([t_h - t_s0]), np.array([m.motor.w_max]), np.array([T_Ar]),
            np.array([sign]))[0][0])
        end = t_h + abs(T_Ar) / fall

        def T_A_late(t):  # noqa: F811 (the held transfer's own rate from the hold on)
            return sign * max(0.0, abs(T_Ar) - fall * (t - t_h))
    if end - b.t > 1e-12:
        def hold(t):  # the motor torque that keeps w_in' = 0 at w_h
            T_A = np.array([T_A_late(ti) for ti in np.atleast_1d(t)])
            T = solve_phase(b.sh, b.sc, {"w_in": w_h, "dw_in": 0.0, "w_out": b.w_out(t),
                                         "T_A": T_A}, ("T_m", "T_B"))
            return T, T_A

        def over(x):  # > 0 where the limit torque no longer raises the speed
            return float(hold(x)[0]["T_m"][0]) - limit(x, w_h)

        t = b.grid(end - b.t)
        k = next((i for i, ti in enumerate(t) if over(ti) > 0), None)
        if k is not None:  # the hold ends there
            lo = t[k - 1] if k else b.t
            t_off = brentq(over, lo, t[k], xtol=1e-12) if over(lo) < 0 else lo
            t = np.append(t[:k], t_off) if t_off > b.t + 1e-12 else t[:0]
        if t.size:
            T, T_A = hold(t)
            b.add(HELD_TRANSFER, t, w_h, T["T_m"], T_A, T["T_B"])
        if end - b.t > 1e-12:
            b.integrate(HELD_TRANSFER, end - b.t, limit, lambda t, w: {"T_A": T_A_late(t)},
                        "T_B")
    return b.t - t1


def _speed_phase(b: _Builder, m, t_s0: float, duration: float) -> None:
    """Theorem 2's speed phase of ``duration`` s from ``t_s0``; in a coupled model in two
    pieces, the motor's ramp and then its limit, so that the ramp's end (a kink in T_m and
    T_A) is a sample and each piece's start extrapolates exactly (the witness's phase
    start, :func:`.certify.from_trajectory`)."""
    def T_m(t, w):
        return m.T_m(t - t_s0, w)

    def known(t, w):
        return {"T_B": 0.0}

    if np.isfinite(m.ramp_rate):
        def ramp_end(t, y):
            return m.T_ramp(t - t_s0, y[0]) - m.motor.T_avail(y[0])
        ramp_end.direction = 1
        b.integrate("speed", duration, T_m, known, "T_A", stop=ramp_end)
    rest = duration - (b.t - t_s0)
    if rest > 1e-12:
        b.integrate("speed", rest, T_m, known, "T_A")


def rate_limited_path(m, t1: float, w1: float, steps: int = 200):
    """The rate-limited torque transfer of Theorem 2 from (t1, w1) as a path: times and
    off-going torques (T_A falling to 0 at the largest rate every element's dTdt_max
    allows), by the RK4 steps in T_A of :func:`.theorem2_batch.rate_limited_transfer`."""
    b = m.batch.take(np.zeros(1, dtype=np.int64))
    y = np.array([[t1], [w1]], dtype=float)
    u = b.T_A(None, y[0], y[1])
    sign = np.where(u < 0, -1.0, 1.0)
    du = -u / steps
    cap = np.maximum(y[1], b.motor.w_max)

    def f(uu, yy):
        r, dw = b.fall(None, yy[0], yy[1], uu, sign)
        dt = -1.0 / (sign * r)
        return np.stack([dt, dw * dt])

    ts, us = [float(y[0][0])], [float(u[0])]
    for _ in range(steps):
        k1 = f(u, y)
        k2 = f(u + du / 2, y + du / 2 * k1)
        k3 = f(u + du / 2, y + du / 2 * k2)
        k4 = f(u + du, y + du * k3)
        y = y + du / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        y[1] = np.minimum(y[1], cap)
        u = u + du
        ts.append(float(y[0][0]))
        us.append(float(u[0]))
    return np.array(ts), np.array(us)


def power_on_downshift(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
                       dTdt_max: float = DEFAULT_DTDT_MAX, name: str = "T07",
                       caption: str = "", smooth_end: bool = False,
                       max_sync_time: float | None = None) -> Trajectory:
    """Theorem 3's strategy (Fig. T07): inertia phase under Theorem 3's motor torque law
    (:func:`gearsym.numeric.theorem3.held_torque_law`: the torque limit, held where the
    off-going friction element would otherwise drive) until the input synchronises with
    gear B, then the torque phase at gear-B speed; the vertex law's where the verdict with
    ``max_sync_time`` is (:func:`uses_vertex_law`)."""
    if sc.w_out0 == 0 and sc.a_out == 0:  # standstill: gear-A speed is gear-B speed, 0
        raise GearsymError(
            f"{sh.arch} {sh.name} at standstill (speed 0, acceleration 0): the input is "
            "already at gear-B speed and stays there, so Theorem 3's strategy has no inertia "
            "phase to end (the motor never synchronises after the start: check says the "
            "downshift is not feasible); give a speed or an acceleration to draw one.")
    # the on-coming element brakes early
    if smooth_end and uses_vertex_law(sh, sc, motor, max_sync_time):
        return early_on_coming_downshift(sh, sc, motor, t_tr, dTdt_max, name, caption)
    law = held_torque_law(sh, motor, sc.w_out0, sc.a_out, sc.T_o)
    T_law = law[0] if law is not None else (lambda t, w: motor.T_max)
    r_B = sh.consts["r_B"]
    # where the output slows down, the law holds the input at n_max until gear-B speed comes
    # down to it: that wait is a phase of its own (its start is a kink of the motor torque)
    w_cap = motor.w_max * (1 - WAIT_SPEED_MARGIN) if sc.a_out < 0 else np.inf
    if r_B * sc.w_out0 > w_cap:
        T_law = _below_limit(T_law, motor, w_cap)
    b = _Builder(sh, sc, motor)
    b.in_gear("gear A", "A", PRE)
    t_s0 = b.t

    w0 = sh.consts["r_A"] * sc.w_out0
    # a coupled model (the motor reaches the output, C5 != 0) locks without a step of the
    # on-coming element's reaction only where the input meets gear B's speed tangentially:
    # the law up to a little below it, then a smooth approach (check's witness)
    gap = max(1.0, 0.02 * abs(r_B * sc.w_out0 - w0)) if smooth_end else 0.0

    to_cap = _to_sync(b, gap, lambda t, w: T_law(t - t_s0, w), lambda t, w: {"T_B": 0.0},
                      "T_A")

    if smooth_end and not sh.off_one_way:  # check's witness (the paper's figures step)
        _release(b, lambda t, w: T_law(t - t_s0, w), RELEASE_RATE * dTdt_max)
    to_cap(w_cap)
    last = b.parts[-1]
    reached = last["w_in"][-1] >= r_B * b.w_out(last["t"][-1]) - gap * (1 + 1e-6) - 1e-9
    if not reached and _at_cap(b, w_cap):
        _settle_and_wait(b, to_cap, w_cap, "B",
                         0.0 if sh.off_one_way else RELEASE_RATE * dTdt_max)
    elif smooth_end and reached:  # (where the law never gets there, nothing to approach)
        _smooth_approach(b, gap, "B", np.inf if sh.off_one_way else dTdt_max)
    t_sync = b.t - t_s0
    b.torque_phase_at("B", t_tr, ramp="A")
    b.in_gear("gear B", "B", POST)
    return b.build(name, caption, {"strategy": "inertia phase, then torque phase",
                                   "sync_time_s": t_sync, "transfer_time_s": t_tr})


def _to_sync(b: _Builder, gap: float, T_m, known, free: str):
    """The inertia phase's integration as a function of a speed cap: ``to_cap(cap)``
    integrates it under the motor torque ``T_m(t, w)`` with the torques ``known(t, w)`` and
    ``free`` solved, until the input is ``gap`` below gear-B speed or at ``cap``."""
    r_B = b.sh.consts["r_B"]

    def to_cap(cap: float) -> None:
        def sync(t, y):
            return max(y[0] - r_B * b.w_out(t) + gap, y[0] - cap)
        sync.direction = 1
        b.integrate("inertia", SYNC_HORIZON, T_m, known, free, stop=sync)

    return to_cap


def _release(b: _Builder, T_m_law, rate: float, released: str = "B") -> None:
    """Theorem 3's adaptation to a coupled gearset (section 4.2.3 of the paper): the motor
    torque cannot jump to the inertia phase's law at its start, as the slipping element's
    torque follows it (``dT/dT_m != 0``) and would step. That element's torque (the
    off-going one of Theorem 3; the on-coming one of the braking downshift, ``released``
    "A") is ramped at ``rate`` from its value at the phase's start to the law's (a moving
    target: the law reads the state), the ``released`` element open, the motor holding
    Definition 1's output torque; the element slips the law's way from the first instant
    (the input's acceleration is affine in its torque between the start value and the
    law's, both of the law's sign). Nothing where the motor does not move it (a dct)."""
    free = "T_A" if released == "B" else "T_B"
    last = b.parts[-1]
    t0, w0, T0 = float(last["t"][-1]), float(last["w_in"][-1]), float(last[free][-1])

    def torque(t: float, w: float, T_m: float) -> float:
        return float(solve_phase(b.sh, b.sc, {"w_in": w, "w_out": b.w_out(t), "T_m": T_m,
                                              f"T_{released}": 0.0}, ("dw_in", free))[free])

    gain = torque(t0, w0, 1.0) - torque(t0, w0, 0.0)  # constant: the C-form is affine
    if abs(gain) < 1e-12 or abs(torque(t0, w0, T_m_law(t0, w0)) - T0) <= 1e-9 * (1 + abs(T0)):
        return

    def T_m(t: float, w: float) -> float:
        law = T_m_law(t, w)
        step, most = torque(t, w, law) - T0, rate * (t - t0)
        return law + (min(max(step, -most), most) - step) / gain

    def caught(t, y):
        return abs(torque(t, y[0], T_m_law(t, y[0])) - T0) - rate * (t - t0)
    caught.direction = -1
    b.integrate("release", 1.0, T_m, lambda t, w: {f"T_{released}": 0.0}, free, stop=caught)


def uses_vertex_law(sh: Shift, sc: Scenario, motor: Motor,
                    max_sync_time: float | None = None) -> bool:
    """Whether Theorem 3's verdict on this scenario (with ``max_sync_time``, check's) is the
    vertex law's (the on-coming element braking early: ``theorem3_batch``'s ``early``)."""
    if not vertex_applies(sh):
        return False
    return bool(theorem3_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, max_sync_time)["early"])


def _vertex_torques(b: _Builder, t0: float):
    """The vertex law (:mod:`.vertex_law`) on the builder's clock (the shift starts at
    ``t0``): T_m(t, w), T_A(t, w) and the vertex's row (1: the early on-coming vertex)."""
    law = vertex_law(b.sh)

    def at(t: float, w: float):
        ev = law.evaluate(b.motor, np.array([w]), np.array([float(b.w_out(t))]),
                          np.array([b.sc.a_out]), np.array([b.sc.T_o]))
        return ev, ev["best"]

    def T_m(t: float, w: float) -> float:
        ev, row = at(t, w)
        return float(pick(ev, row, "T_m")[0])

    def T_A(t: float, w: float) -> float:
        ev, row = at(t, w)
        return float(pick(ev, row, "T_A")[0])

    def row(t: float, w: float) -> int:
        return int(at(t, w)[1][0])
    return T_m, T_A, row


def early_on_coming_downshift(sh: Shift, sc: Scenario, motor: Motor, t_tr: float,
                              dTdt_max: float, name: str = "T07",
                              caption: str = "") -> Trajectory:
    """Theorem 3's strategy where the vertex law decides (docs/theorem3.md, "Early on-coming
    torque on coupled models"): the off-going element's torque ramped to the held-torque
    law's (:func:`_release`), then, where the law's vertex is the early on-coming one, the
    on-coming element's ramped to its (the motor rising to T_avail), the inertia phase under
    the vertex law up to a little below gear-B speed, the smooth approach (with both elements
    modulated where the on-coming one still brakes: :func:`_tie_up_approach`), the torque
    phase at gear-B speed and gear B. A wait at the motor's speed limit is built where the
    on-coming element carries nothing by then (``_settle_and_wait``)."""
    b = _Builder(sh, sc, motor)
    b.in_gear("gear A", "A", PRE)
    t_s0, rate = b.t, RELEASE_RATE * dTdt_max
    r_B = sh.consts["r_B"]
    held = held_torque_law(sh, motor, sc.w_out0, sc.a_out, sc.T_o)[0]
    w_cap = motor.w_max * (1 - WAIT_SPEED_MARGIN) if sc.a_out < 0 else np.inf
    limit = motor  # before a wait at n_max: the motor kept below T_avail there (_below_limit)
    if r_B * sc.w_out0 > w_cap:
        held = _below_limit(held, motor, w_cap)
        limit = replace(motor, T_max=min(motor.T_max, (1 - WAIT_TORQUE_MARGIN)
                                         * float(motor.T_avail(w_cap))))
    b.motor = limit  # the vertex law's torque bound (build() checks the true one)
    _release(b, lambda t, w: held(t - t_s0, w), rate)
    T_m, T_A, row = _vertex_torques(b, t_s0)
    if row(b.t, b.parts[-1]["w_in"][-1]) == 1:
        _release(b, lambda t, w: float(limit.T_avail(w)), rate, "A")
    w0 = sh.consts["r_A"] * sc.w_out0
    gap = max(1.0, 0.02 * abs(r_B * sc.w_out0 - w0))

    to_cap = _to_sync(b, gap, T_m, lambda t, w: {"T_A": T_A(t, w)}, "T_B")

    to_cap(w_cap)
    if _at_cap(b, w_cap) and abs(b.parts[-1]["T_B"][-1]) > 1e-9:
        _tie_up_settle_and_wait(b, to_cap, w_cap, rate)
    elif _at_cap(b, w_cap):
        _settle_and_wait(b, to_cap, w_cap, "B", rate)
    elif abs(b.parts[-1]["T_B"][-1]) <= 1e-9 * (1 + abs(b.parts[-1]["T_m"][-1])):
        _smooth_approach(b, gap, "B", dTdt_max)
    else:
        _tie_up_approach(b, gap, T_m, dTdt_max)
    t_sync = b.t - t_s0
    b.motor = motor
    b.torque_phase_at("B", t_tr, ramp="A")
    b.in_gear("gear B", "B", POST)
    return b.build(name, caption, {"strategy": "inertia phase with the on-coming element "
                                   "braking early, then torque phase",
                                   "sync_time_s": t_sync, "transfer_time_s": t_tr})


def _tie_up_settle_and_wait(b: _Builder, to_cap, w_cap: float, rate: float) -> None:
    """``_settle_and_wait`` where the vertex law reaches the motor speed limit ``w_cap`` with
    the on-coming element braking: the motor stays at T_avail and the off-going element's
    braking torque rises (the on-coming one follows from the output equation, a tie-up),
    both within ``rate``, until w_in' = 0 (``settle``); then the wait and the approach with
    the motor torque fixed and both elements modulated. The inertia phase is rebuilt to end short of
    ``w_cap`` by the speed the settle gains (1.25 times its estimate). ``b.motor`` is the
    bound of the law (:data:`WAIT_TORQUE_MARGIN` below T_avail at the wait's speed)."""
    sign = np.sign(b.sh.consts["k_A"])
    last = b.parts[-1]
    t1, w1 = float(last["t"][-1]), float(last["w_in"][-1])

    def T_av(t, w):  # b.motor: below T_avail at the wait's speed (_below_limit's margin)
        return float(b.motor.T_avail(w))

    def state(t, w, T_A):
        return solve_phase(b.sh, b.sc, {"w_in": w, "w_out": b.w_out(t), "T_m": T_av(t, w),
                                        "T_A": T_A}, ("dw_in", "T_B"))

    def dw(t, w, T_A):
        return float(state(t, w, T_A)["dw_in"])

    slope = dw(t1, w1, sign) - dw(t1, w1, 0.0)  # w_in' per unit braking T_A (< 0: a tie-up)
    # the on-coming torque follows at -C7/C8 times the off-going one's rate: both within rate
    follow = abs(float(state(t1, w1, sign)["T_B"] - state(t1, w1, 0.0)["T_B"]))
    rate = rate / max(1.0, follow)
    gained = 0.5 * dw(t1, w1, 0.0) ** 2 / (rate * abs(slope))
    b.parts.pop()
    b.t = float(b.parts[-1]["t"][-1])
    to_cap(w_cap - 1.25 * gained - 1e-9 * w_cap)
    t0 = b.t

    def known(t, w):
        return {"T_A": sign * rate * (t - t0)}

    def held(t, y):
        return dw(t, y[0], known(t, y[0])["T_A"])
    held.direction = -1
    b.integrate("settle", 1.0, T_av, known, "T_B", stop=held)
    w_hold = float(b.parts[-1]["w_in"][-1])
    _wait_and_approach(b, "B", lambda t, w: T_av(t, w_hold))


def _tie_up_approach(b: _Builder, gap: float, T_m_of, rate: float) -> None:
    """From ``gap`` below gear-B speed onto it tangentially (the Hermite of
    :meth:`_Builder.inertia_to`), the motor torque kept at the vertex law's and both
    elements modulated: slowing the input below the law's rate at a fixed motor torque
    takes more braking torque on both (a tie-up along the polygon's unbounded edge), so both
    keep their slip's sign. Monotone while its duration is at most 3 gap over the relative
    speed's rate; the shortest of 2 gap / rel, 4 and 16 times that whose element torques move
    within ``rate``."""
    law = b.parts[-1]
    rel = (law["w_in"][-1] - law["w_in"][-2]) / (law["t"][-1] - law["t"][-2]) \
        - b.sh.consts["r_B"] * b.sc.a_out
    base = 2 * gap / max(rel, 1e-9)
    best = None
    for k in (1.0, 1.4, 2.0, 4.0):  # up to 8 gap / rel: still below gear-B speed (Hermite)
        b.inertia_to("B", min(5.0, max(4 * DT, k * base)), "B", T_m_of)
        part = b.parts.pop()
        steps = np.diff(np.concatenate((law["t"][-1:], part["t"])))
        peak = max(float(np.max(np.abs(np.diff(np.concatenate((law[e][-1:], part[e]))))
                                / steps)) for e in ("T_A", "T_B"))
        if best is None or peak < best[0]:
            best = (peak, part)
        if peak <= rate:
            break
    b.parts.append(best[1])
    b.t = float(best[1]["t"][-1])


def braking_downshift(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
                      inertia: float = 0.25, name: str = "T03",
                      caption: str = "", dTdt_max: float = DEFAULT_DTDT_MAX) -> Trajectory:
    """Scenario 3 (Fig. T03): the on-coming element takes the braking torque at gear-A speed
    (it slips with negative torque), then the input is brought up to gear-B speed."""
    b = _Builder(sh, sc, motor)
    b.in_gear("gear A", "A", PRE)
    b.torque_phase_at("A", t_tr, ramp="B")
    r_B, w_cap = sh.consts["r_B"], motor.w_max * (1 - WAIT_SPEED_MARGIN)
    if sc.a_out < 0 and r_B * b.w_out(b.t) > w_cap:
        # gear-B speed above the motor's limit: the verdict's construction (regen_batch), the
        # inertia phase under its law up to n_max, the wait there until the slowing vehicle
        # brings gear-B speed down to it, then the approach
        T_law = _below_limit(inertia_law(sh, motor, sc), motor, w_cap)

        to_cap = _to_sync(b, 0.0, lambda t, w: T_law(t - PRE, w), lambda t, w: {"T_A": 0.0},
                          "T_B")

        if not sh.on_one_way:
            _release(b, lambda t, w: T_law(t - PRE, w), RELEASE_RATE * dTdt_max, "A")
        to_cap(w_cap)
        if _at_cap(b, w_cap):
            _settle_and_wait(b, to_cap, w_cap, "A",
                             0.0 if sh.on_one_way else RELEASE_RATE * dTdt_max)
    else:
        b.inertia_within_limits("B", "A", inertia)
        part = b.parts[-1]
        if np.any(np.abs(part["T_m"]) > motor.T_avail(np.abs(part["w_in"])) + 1e-9):
            # no smooth inertia phase of up to 1 s within the motor limit: the verdict's
            # own, its law (at the limit) up to a little below gear-B speed, then the
            # smooth approach (regen_batch's inertia phase)
            b.parts.pop()
            b.t = float(b.parts[-1]["t"][-1])
            T_law = inertia_law(sh, motor, sc)
            gap = max(1.0, 0.02 * abs(r_B * b.w_out(b.t) - b.parts[-1]["w_in"][-1]))

            def near(t, y):
                return y[0] - r_B * b.w_out(t) + gap
            near.direction = 1
            if not sh.on_one_way:
                _release(b, lambda t, w: T_law(t - PRE, w), RELEASE_RATE * dTdt_max, "A")
            b.integrate("inertia", SYNC_HORIZON, lambda t, w: T_law(t - PRE, w),
                        lambda t, w: {"T_A": 0.0}, "T_B", stop=near)
            _smooth_approach(b, gap, "A", np.inf if sh.on_one_way else dTdt_max)
    b.in_gear("gear B", "B", POST)
    return b.build(name, caption, {"strategy": "torque phase, then inertia phase",
                                   "transfer_time_s": t_tr})


def _smooth_approach(b: _Builder, gap: float, released: str, rate: float = np.inf) -> None:
    """From ``gap`` below gear-B speed (the inertia phase's law just stopped there) onto it
    tangentially, so that the on-coming element locks without a step of its reaction: the
    cubic Hermite of :meth:`_Builder.inertia_to` from (-gap, rel) to (0, 0) relative to
    gear-B speed, a phase of its own (``approach``), stays below it (monotone) while
    rel * duration <= 3 gap (Fritsch-Carlson): 2 gap / rel, a longer one where the motor
    limit needs it only up to that bound, sampled at :data:`APPROACH_STEPS` steps at least
    (the replay interpolates the witness's samples linearly, and the Hermite bends the motor
    torque within a few ms). The Hermite bends the input's speed at once, and the slipping
    element's torque (which follows the motor's in a coupled model) moves as fast as
    1 / gap^2: where it would move faster than ``rate``, the law's phase is cut back to twice
    the gap (at its own samples), up to 8 times or to its first sample; the slowest approach
    where none keeps the rate."""
    law = b.parts[-1]
    free = "T_A" if released == "B" else "T_B"
    r_B = b.sh.consts["r_B"]
    rel_speed = law["w_in"] - r_B * b.w_out(law["t"])
    best = None  # (peak rate, the approach, the cut law phase)
    for k in range(9):
        below = np.flatnonzero(rel_speed <= -gap * 2**k * (1 - 1e-9))
        i = int(below[-1]) if below.size and below[-1] >= 1 else 1  # at least gap below
        cut = {key: v[: i + 1] for key, v in law.items()}
        b.parts[-1], b.t = cut, float(cut["t"][-1])
        here = -float(rel_speed[i])
        rel = (cut["w_in"][-1] - cut["w_in"][-2]) / (cut["t"][-1] - cut["t"][-2]) \
            - r_B * b.sc.a_out
        monotone = min(5.0, 3 * here / max(rel, 1e-9))
        part = _monotone_approach(b, released, monotone)
        steps = np.diff(np.concatenate((cut["t"][-1:], part["t"])))
        peak = float(np.max(np.abs(np.diff(np.concatenate((cut[free][-1:], part[free]))))
                            / steps))
        if best is None or peak < best[0]:
            best = (peak, part, cut)
        if peak <= rate or i == 1:
            break
    b.parts[-1] = best[2]
    b.parts.append(best[1])
    b.t = float(best[1]["t"][-1])


def _monotone_approach(b: _Builder, released: str, monotone: float) -> dict:
    """The approach of :func:`_smooth_approach` (popped from the builder, returned): the
    Hermite onto gear-B speed over 2/3 of the ``monotone`` bound, or longer up to it where
    the motor limit needs it."""
    for share in (2 / 3, 5 / 6, 1.0):
        duration = share * monotone
        b.inertia_to("B", duration, released, step=min(DT, duration / APPROACH_STEPS))
        part = b.parts.pop()
        b.t = float(b.parts[-1]["t"][-1])
        part["phase"][:] = "approach"
        if np.all(np.abs(part["T_m"]) <= b.motor.T_avail(np.abs(part["w_in"])) + 1e-9):
            break
    return part


def _below_limit(T_law, motor: Motor, w_cap: float):
    """The motor torque law ``T_law(t, w)`` of the inertia phase before a wait, kept within
    (1 - :data:`WAIT_TORQUE_MARGIN`) T_avail(w_cap), the least T_avail up to the wait: a
    constant where the law is at the limit (as on the dct), which the witness's samples,
    interpolated linearly, carry exactly (P_max / w is convex, and the replay's open-loop
    speed error at the wait's start is what the wait keeps until the lock)."""
    cap = (1 - WAIT_TORQUE_MARGIN) * float(motor.T_avail(w_cap))

    def T_m(t: float, w: float) -> float:
        return min(max(T_law(t, w), -cap), cap)
    return T_m


def _at_cap(b: _Builder, w_cap: float) -> bool:
    """Whether the inertia phase just built stopped at the speed limit ``w_cap`` with
    gear-B speed still above it (and coming down: the output slows)."""
    last = b.parts[-1]
    w, t = last["w_in"][-1], last["t"][-1]
    return bool(b.sc.a_out < 0 and w >= w_cap * (1 - 1e-9)
                and b.sh.consts["r_B"] * b.w_out(t) > w)


def _settle_and_wait(b: _Builder, to_cap, w_cap: float, released: str, rate: float) -> None:
    """The inertia phase just built by ``to_cap(cap)`` stopped at the speed limit ``w_cap``;
    the wait there holds ``w_in' = 0``. In a coupled model the motor torque that holds the
    input moves the slipping element's torque (its reaction follows the motor's), so the
    step from the inertia phase's torque to the holding one would be a step of that element
    (over ``dTdt_max``). Rebuilt: the inertia phase ends short of ``w_cap`` by the speed the
    input still gains while the motor torque moves to the holding one, slowly enough that
    the element's torque changes at ``rate`` at most (``settle``, ``w_in'`` falling to 0),
    then the wait and the approach (:func:`_wait_and_approach`). ``rate`` 0: a one-way
    element, nothing to settle."""
    free = "T_B" if released == "A" else "T_A"
    last = b.parts[-1]
    t1, w1, T1 = float(last["t"][-1]), float(last["w_in"][-1]), float(last["T_m"][-1])

    def state(t, w, T_m):
        return solve_phase(b.sh, b.sc, {"w_in": w, "w_out": b.w_out(t), "T_m": T_m,
                                         f"T_{released}": 0.0}, ("dw_in", free))

    def hold(t, w):
        return float(solve_phase(b.sh, b.sc, {"w_in": w, "dw_in": 0.0, "w_out": b.w_out(t),
                                              f"T_{released}": 0.0}, ("T_m", free))["T_m"])

    gain = float(state(t1, w1, 1.0)[free] - state(t1, w1, 0.0)[free])
    if rate <= 0 or abs(gain) < 1e-12:
        _wait_and_approach(b, released)
        return
    rate_m = rate / abs(gain)  # the motor torque's rate that moves the element at ``rate``
    gained = 0.5 * float(state(t1, w1, T1)["dw_in"]) * abs(hold(t1, w1) - T1) / rate_m
    b.parts.pop()
    b.t = float(b.parts[-1]["t"][-1])
    to_cap(w_cap - 1.25 * gained - 1e-9 * w_cap)
    last = b.parts[-1]
    t0, T0 = float(last["t"][-1]), float(last["T_m"][-1])

    def T_m(t, w):
        most = rate_m * (t - t0)
        return T0 + min(max(hold(t, w) - T0, -most), most)

    def caught(t, y):
        return abs(hold(t, y[0]) - T0) - rate_m * (t - t0)
    caught.direction = -1
    b.integrate("settle", 1.0, T_m, lambda t, w: {f"T_{released}": 0.0}, free, stop=caught)
    _wait_and_approach(b, released)


def _wait_and_approach(b: _Builder, released: str, T_m_of=None):
    """The wait at the motor speed limit (the verdicts': Theorem 3's held-torque law,
    regen_batch's step (3)): the input held at its speed until the falling gear-B speed
    r_B w_out(t) is :data:`APPROACH` s from it, then brought down onto it tangentially (the
    Hermite blend from slope 0 to r_B w_out' is then a parabola, below gear-B speed until it
    meets it: the on-coming element's slip keeps its sign and it locks without a step)."""
    w_cap = float(b.parts[-1]["w_in"][-1])
    t_h = PRE + (w_cap / b.sh.consts["r_B"] - b.sc.w_out0) / b.sc.a_out  # gear B at w_cap
    tau = min(APPROACH, max(t_h - b.t, DT) / 2)
    if t_h - tau - b.t > DT:
        b.hold_speed("wait", w_cap, t_h - tau - b.t, released, T_m_of)
    b.inertia_to("B", t_h + tau - b.t, released, T_m_of)
    b.parts[-1]["phase"][:] = "approach"  # a phase of its own: the witness samples per phase


def braking_upshift(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
                    dTdt_max: float = DEFAULT_DTDT_MAX, inertia: float = UPSHIFT_INERTIA,
                    name: str = "",
                    caption: str = "") -> Trajectory:
    """A braking upshift (the motor braking, |r_B| < |r_A|), in the order braking allows: the
    off-going element slips the way the input falls (from gear-A to gear-B speed) and so
    carries the braking torque through the inertia phase (Eq:T1); the on-coming one slips the
    way gear A's speed leaves it and carries, where needed, part of the torque that
    decelerates the input (:func:`braking_inertia`; a one-way one carries none before it
    locks, Eq:torqueOWC); then the torque phase at gear-B speed
    hands the braking torque over (T_A falling to 0). The on-coming element cannot take the
    braking torque first: before it locks it slips the way that would need a driving torque
    (docs/certify.md, the oracle's braking order)."""
    b = _Builder(sh, sc, motor)
    b.in_gear("gear A", "A", PRE)
    info = braking_inertia(b, dTdt_max, inertia)
    b.torque_phase_at("B", t_tr, ramp="A")
    b.in_gear("gear B", "B", POST)
    return b.build(name, caption, {"strategy": "inertia phase, then torque phase",
                                   "transfer_time_s": t_tr, **info})


#: the braking upshift's inertia phase: the share of T_avail (motor) and of |T_A0| (the
#: off-going element's torque, of its slip's sign) kept free at the bump's peak (scaled by
#: it, none at the ends); the replay runs at a speed up to a few 1e-4 off the plan and is
#: judged against the limit itself
BRAKING_MARGIN = (2e-3, 0.05)
#: s, the longest inertia phase of the braking upshift (less where the vehicle stops first)
BRAKING_LONGEST = 5.0


def braking_inertia(b: _Builder, dTdt_max: float, duration: float = UPSHIFT_INERTIA) -> dict:
    """The braking upshift's inertia phase: the input brought to gear-B speed by the Hermite
    blend of :meth:`_Builder.inertia_to`, the off-going element slipping, and the on-coming
    one slipping too with the torque ``T_B = s_B c h(t)`` (``s_B`` the sign of its slip,
    Eq:T1; ``h = 4 x (1 - x)`` a bump from 0 to 0, so B opens and locks at zero torque). The
    two C-form equations (Definition 1 holds T_o) give T_m and T_A, affine in ``c``. B-open
    (``c = 0``) braking harder with the motor drives T_A, in a planetary (``C5 != 0``),
    towards and through zero while A slips; B's torque keeps it of its slip's sign and
    relieves the motor (in the dct it relieves the motor only). ``c`` is the least that
    keeps the motor within T_avail(w) and T_A of its slip's sign (with
    :data:`BRAKING_MARGIN`); ``c = 0`` for a one-way on-coming element, which carries
    nothing while it slips (Eq:torqueOWC) and takes its torque once it locks at gear-B speed,
    in the torque phase. The duration is ``duration`` (the verdict's,
    :data:`.regen.UPSHIFT_INERTIA`), or where no such ``c`` exists or a torque rate would
    exceed ``dTdt_max``, the shortest longer one (in steps of 10 %), which ends the shift
    later than the verdict judged gear B. Returns the construction's figures; where none
    exists up to :data:`BRAKING_LONGEST`, the longest is kept (its samples saturated)."""
    sh, sc, motor = b.sh, b.sc, b.motor
    stop = -sc.w_out0 / sc.a_out if sc.a_out < 0 else np.inf
    longest = min(BRAKING_LONGEST, 0.9 * stop)
    eps_m, eps_a = BRAKING_MARGIN
    while True:
        b.inertia_to("B", duration, released="B")  # B open: (T_m0, T_A0) of the blend
        part = b.parts[-1]
        t, w = part["t"], part["w_in"]
        x = (t - b.parts[-2]["t"][-1]) / duration
        h = 4 * x * (1 - x)
        w_out = b.w_out(t)
        mid = len(t) // 2
        s_A, s_B = (np.sign(sh.consts[f"k_{e}"] * (w[mid] - sh.consts[f"r_{e}"] * w_out[mid]))
                    or 1.0 for e in "AB")
        # T_m and T_A per N m of T_B at a fixed speed (the C-form is affine: constant gains)
        one, nil = (solve_phase(sh, sc, {"w_in": 0.0, "dw_in": 0.0, "w_out": 0.0, "T_B": T},
                                ("T_m", "T_A")) for T in (1.0, 0.0))
        alpha, beta = float(one["T_m"] - nil["T_m"]), float(one["T_A"] - nil["T_A"])
        T_m0, T_A0 = part["T_m"], part["T_A"]
        avail = motor.T_avail(np.abs(w)) * (1 - eps_m * h)
        need_A = eps_a * abs(T_A0[0]) * h
        # each constraint as k c >= r: the motor's two sides and T_A's sign
        k = np.concatenate([-alpha * s_B * h, alpha * s_B * h, s_A * beta * s_B * h])
        r = np.concatenate([T_m0 - avail, -avail - T_m0, need_A - s_A * T_A0])
        c = _least_c(k, r)
        if sh.on_one_way and c is not None and c > 0:
            c = None  # B open is too hard on the motor or on T_A's sign: a longer phase
        if c is not None:
            T_B = s_B * c * h
            T_m, T_A = T_m0 + alpha * T_B, T_A0 + beta * T_B
            rate = max(_peak_rate(t, T_A, b.parts[-2]["T_A"][-1]),
                       _peak_rate(t, T_B, 0.0))
            if rate <= dTdt_max:
                part["T_m"], part["T_A"], part["T_B"] = T_m, T_A, T_B
                return {"inertia_s": duration, "on_coming_peak_torque_Nm": float(s_B * c)}
        if duration >= longest - 1e-12:
            return {"inertia_s": duration, "on_coming_peak_torque_Nm": float("nan")}
        b.parts.pop()
        b.t = float(b.parts[-1]["t"][-1])
        duration = min(longest, 1.1 * duration)


def _least_c(k: np.ndarray, r: np.ndarray, tol: float = 1e-9) -> float | None:
    """The least c >= 0 with k c >= r everywhere (None if there is none)."""
    pos, neg, flat = k > tol, k < -tol, np.abs(k) <= tol
    if np.any(r[flat] > 1e-9 * (1 + np.abs(r[flat]))):
        return None
    lo = max(0.0, float(np.max(r[pos] / k[pos]))) if pos.any() else 0.0
    hi = float(np.min(r[neg] / k[neg])) if neg.any() else np.inf
    return lo if lo <= hi else None


def _peak_rate(t: np.ndarray, T: np.ndarray, before: float) -> float:
    """The largest rate of a torque sampled at ``t``, from ``before`` one step earlier."""
    dt = np.diff(np.concatenate(([t[0] - DT], t)))
    return float(np.max(np.abs(np.diff(np.concatenate(([before], T))) / dt)))


def for_setup(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
              dTdt_max: float = DEFAULT_DTDT_MAX, name: str = "", caption: str = "",
              transfer_profile: str = "rate-limited",
              max_sync_time: float | None = None) -> Trajectory:
    """The trajectory of the strategy that the deciding theorem's proof uses
    (:func:`gearsym.numeric.check.theorem_for`); ``transfer_profile`` and ``max_sync_time``
    as for ``check``."""
    which = theorem_for(sh, sc)
    name = name or f"{sh.arch}_{sh.name.replace(':', '_')}"
    if which == "regen" and sh.upshift:
        return braking_upshift(sh, sc, motor, t_tr, dTdt_max, name=name, caption=caption)
    if which == "regen":
        return braking_downshift(sh, sc, motor, t_tr, name=name, caption=caption,
                                 dTdt_max=dTdt_max)
    if which == "1":
        return one_way_upshift(sh, sc, motor, t_tr, name=name, caption=caption,
                               within_limits=True)
    if which == "2":
        # just past the smallest sufficient Delta_M; at it exactly where a longer speed phase
        # would break a limit or the off-going element's law (its torque, which follows the
        # motor's in a planetary, can cross zero while it slips: docs/certify.md)
        tr = friction_upshift(sh, sc, motor, t_tr, dTdt_max, name=name, caption=caption,
                              profile=transfer_profile, start="verdict")
        if tr.saturated.any():
            tr = friction_upshift(sh, sc, motor, t_tr, dTdt_max, name=name, caption=caption,
                                  profile=transfer_profile, start="smallest")
        return tr
    return power_on_downshift(sh, sc, motor, t_tr, dTdt_max, name=name, caption=caption,
                              smooth_end=abs(sh.consts["C5"]) > 1e-12,
                              max_sync_time=max_sync_time)
