"""The feasibility boundary per speed (for a TCU), searched as the C boundary searches it.

At a fixed speed every closed-form criterion of ``check``'s verdict is affine in the
acceleration a (Definition 1's wheel load ``T_o = T_v + m r_w a_r``, the C-form outputs
``stuck_A``, ``stuck_B``, ``theorem1`` with the exact gains SymPy derived, ``cform.*_affine``),
or a product of two such lines (the motor power ``P_m = w_in T_m`` at the end of Theorem 1's
torque phase, Eq:Pttr). Their roots split the searched range into intervals on which that
part of the verdict is constant:

- where the motor brakes (the regen shift, but for a forward downshift, whose inertia phase
  is integrated and scanned) or Theorem 1 decides, the verdict is constant on the interval:
  one verdict at its midpoint decides it and the boundary is the root itself;
- where Theorem 2 (the speed phase and the transfer, integrated) or Theorem 3 (the first root
  of Eq:thm3adapt, or the held-torque phase) decides, :data:`SCAN` + 1 evenly spaced points
  are scanned from the searched end inwards (with the map's own grid values inside the
  interval) and the first change of verdict is refined to ``tol`` (a bracketed root,
  :data:`SPLIT` points a round);
- where ``check`` decides before the shift (a one-way element that would lock a gear, the
  motor over speed in gear A, a demand over 100 %), nothing is feasible.

This is ``gearsym_boundary.c``'s search (its ``breakpoints`` and ``search``), so the Python and
the C boundaries agree, and a feasible band narrower than the map's grid step is found.

A new criterion of the verdict that is affine in the acceleration (or a product of two affine
quantities) is one more function in :data:`CRITERIA` returning its roots; the same root goes
into ``breakpoints`` in ``gearsym_boundary.c``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from ..generated import cform
from ..generated import vehicle as vehicle_load
from ..units import KMH, PERCENT
from .adapters import call, scenario
from .check import braking, driving_theorem
from .gear_b import one_way_locks
from .one_way_idle import first_lock, idle_locks
from .regen import forward_downshift
from .theorem1 import carries_after_inertia
from .types import Motor, Shift
from .vehicle import Vehicle

SCAN = 64  # samples per interval where Theorem 2 or 3 decides (GEARSYM_SCAN in the C)
SPLIT = 4  # points of a bracket per round of its refinement
DEMAND_SLACK = 1e-9  # check: a demand over 1 + 1e-9 is over 100 % (GEARSYM_DEMAND_SLACK)
EDGE = 1e-12  # roots nearer a range end than this (relative) split nothing (GEARSYM_EDGE)


@dataclass(frozen=True)
class Line:
    """A quantity affine in the acceleration at each speed: ``q0 + q1 a`` (arrays by speed)."""

    q0: np.ndarray
    q1: np.ndarray

    def root(self, target) -> np.ndarray:
        """Where the line equals ``target`` (nan where it is flat)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.q1 != 0, (target - self.q0) / self.q1, np.nan)


def product_roots(p: Line, q: Line, target: float) -> tuple[np.ndarray, np.ndarray]:
    """Where ``p(a) q(a) = target``: the two roots of the quadratic (nan where complex), the
    larger-magnitude one first, without cancellation (as ``add_quadratic`` in the C)."""
    A, B, C = p.q1 * q.q1, p.q0 * q.q1 + p.q1 * q.q0, p.q0 * q.q0 - target
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = B * B - 4 * A * C
        s = np.sqrt(np.where(disc >= 0, disc, np.nan))
        h = -0.5 * (B + np.where(B >= 0, s, -s))
        linear = -C / B
        r1 = np.where(A != 0, h / A, linear)
        r2 = np.where((A != 0) & (h != 0), C / h, np.nan)
    return r1, r2


class Along:
    """One shift at an array of speeds (m/s): the C-form outputs along the acceleration a,
    with Definition 1's wheel load ``T_o(a) = T_v + m r_w a`` and ``dw_out = a_out = k a``,
    ``k = F / r_w``. ``theorem`` is check's dispatch where the motor drives (1, 2 or 3)."""

    def __init__(self, sh: Shift, veh: Vehicle, motor: Motor, speed: np.ndarray, t_tr: float,
                 theorem: str) -> None:
        self.sh, self.veh, self.motor, self.t_tr, self.theorem = sh, veh, motor, t_tr, theorem
        self.speed = np.asarray(speed, float)
        road = dict(m=veh.m, r_w=veh.r_w, A_f=veh.A_f, C_d=veh.C_d, C_r=veh.C_r, rho=veh.rho,
                    g=veh.g, alpha=veh.alpha, v=self.speed)
        g = vehicle_load.output_torque_affine(**road)
        self.k = sh.consts["F"] / veh.r_w
        self.w_out0 = self.k * self.speed
        self.load = Line(np.broadcast_to(g["T_o"], self.speed.shape),
                         np.broadcast_to(g["T_o/a_r"], self.speed.shape))

    def line(self, fn: str, output: str, t_end: float = 0.0) -> Line:
        """``output`` of ``cform.<fn>`` (affine in w_out, dw_out, T_o; gains from
        ``cform.<fn>_affine``) at w_out = w_out0 + a_out t_end, dw_out = a_out = k a and the
        scenario's T_o(a)."""
        g = call(getattr(cform, fn + "_affine"), self.sh.consts)
        gw, gd, gT = (g.get(f"{output}/{x}", 0.0) for x in ("w_out", "dw_out", "T_o"))
        q0 = g[output] + gw * self.w_out0 + gT * self.load.q0
        q1 = gw * self.k * t_end + gd * self.k + gT * self.load.q1
        return Line(np.broadcast_to(q0, self.speed.shape), np.broadcast_to(q1, self.speed.shape))

    def avail(self, ratio: str) -> np.ndarray:
        """The motor torque available at the start in the gear of ``ratio`` (r_A, r_B)."""
        return self.motor.T_avail(self.sh.consts[ratio] * self.w_out0)


# ---------------------------------------------------------------- the criteria
def _gear_A(c: Along) -> Iterator[np.ndarray]:
    """The motor torque in gear A (stuck_A): 0 (it brakes: the regen shift), and +-100 %
    demand (check's override before the shift; the regen shift's motor limit in gear A)."""
    T = c.line("stuck_A", "T_m")
    yield T.root(0.0)
    for sign in (1, -1):
        yield T.root(sign * (1 + DEMAND_SLACK) * c.avail("r_A"))


def _off_going(c: Along) -> Iterator[np.ndarray]:
    """The off-going torque in gear A (stuck_A): a one-way element braking (regen), the
    friction element that would have to drive (Theorem 2's T_A k_A <= 0)."""
    yield c.line("stuck_A", "T_A").root(0.0)


def _gear_B(c: Along) -> Iterator[np.ndarray]:
    """Gear B at the start speed (stuck_B): the regen shift's motor limit, +-avail(r_B w_out0),
    and the on-coming one-way element's torque, 0."""
    T = c.line("stuck_B", "T_m")
    for sign in (1, -1):
        yield T.root(sign * (1 + DEMAND_SLACK) * c.avail("r_B"))
    yield c.line("stuck_B", "T_B").root(0.0)


def _theorem1_end(c: Along) -> Iterator[np.ndarray]:
    """Theorem 1: at the end of the torque phase (w_out = w_out0 + a_out t_tr, gear-A speed)
    the motor torque at T_max, the motor speed at n_max (and 0), the power w_in T_m at P_max
    (Eq:Pttr)."""
    if c.theorem != "1":
        return
    T = c.line("theorem1", "T_m", c.t_tr)
    r_A = c.sh.consts["r_A"]
    w = Line(r_A * c.w_out0, np.broadcast_to(r_A * c.k * c.t_tr, c.speed.shape))
    yield T.root(c.motor.T_max)
    yield w.root(c.motor.w_max)
    yield w.root(0.0)
    if np.isfinite(c.motor.P_max):
        yield from product_roots(w, T, c.motor.P_max)


def _gear_B_end(c: Along) -> Iterator[np.ndarray]:
    """Gear B at the end of Theorem 1's construction (t_tr, :mod:`.gear_b`): the motor
    torque gear B stuck needs at w_out = w_out0 + a_out t_tr at +-T_max, the speed r_B w_out
    at n_max (and 0), the power |w T_m| at P_max."""
    if c.theorem != "1":
        return
    T = c.line("stuck_B", "T_m", c.t_tr)
    r_B = c.sh.consts["r_B"]
    w = Line(r_B * c.w_out0, np.broadcast_to(r_B * c.k * c.t_tr, c.speed.shape))
    for sign in (1, -1):
        yield T.root(sign * c.motor.T_max)
    yield w.root(c.motor.w_max)
    yield w.root(0.0)
    if np.isfinite(c.motor.P_max):
        for sign in (1, -1):
            yield from product_roots(w, T, sign * c.motor.P_max)


def _standstill(c: Along) -> Iterator[np.ndarray]:
    """At standstill the output turns the way the acceleration does, so where a one-way
    element would lock a gear (:func:`.gear_b.one_way_locks`) and whether the input turns
    backwards in gear A (:func:`.check.input_backwards`, no verdict) change at a = 0."""
    yield np.where(c.speed == 0, 0.0, np.nan)


#: Every closed-form criterion of the verdict, as roots in the acceleration (by speed). Add a
#: criterion here (and to ``breakpoints`` in gearsym_boundary.c) when the verdict gains one.
CRITERIA: tuple[Callable[[Along], Iterator[np.ndarray]], ...] = (
    _gear_A, _off_going, _gear_B, _theorem1_end, _gear_B_end, _standstill)

#: The theorems whose whole verdict is a combination of :data:`CRITERIA`' signs, hence
#: constant between their roots (one verdict per interval). A criterion that is not affine in
#: the acceleration (nor a product of two affine ones) takes its theorem out of this set: its
#: intervals are then scanned, as Theorems 2 and 3 are.
CLOSED_FORM = frozenset({"regen", "1"})


def breakpoints(c: Along) -> np.ndarray:
    """Every root of :data:`CRITERIA`, shape (speeds, roots), nan where a criterion has none."""
    roots = [np.broadcast_to(np.asarray(r, float), c.speed.shape)
             for crit in CRITERIA for r in crit(c)]
    return np.stack(roots, axis=1) if roots else np.zeros((c.speed.size, 0))


# ---------------------------------------------------------------- the search
class _Verdicts:
    """check's verdict (``feasible == 1``) at (speed row, acceleration) points, batched and
    remembered: the two sides of a speed share their scans, the map's grid is known."""

    def __init__(self, c: Along, max_sync: float | None, profile: str = "rate-limited",
                 inertia: bool = True) -> None:
        self.c, self.max_sync, self.profile, self.memo = c, max_sync, profile, {}
        self.inertia = inertia

    def __call__(self, rows, accel) -> np.ndarray:
        keys = list(zip(np.asarray(rows, int).tolist(), np.asarray(accel, float).tolist()))
        todo = [k for k in dict.fromkeys(keys) if k not in self.memo]
        if todo:
            from .envelope import verdicts

            r, x = (np.array(t) for t in zip(*todo))
            cells = verdicts(self.c.sh, self.c.veh, self.c.motor, self.c.speed[r.astype(int)],
                             accel=x.astype(float), t_tr=self.c.t_tr,
                             max_sync_time=self.max_sync, figures=False,
                             transfer_profile=self.profile, inertia=self.inertia)
            self.memo.update(zip(todo, (cells.feasible == 1.0).tolist()))
        return np.array([self.memo[k] for k in keys], bool)


class _AfterInertia:
    """Theorem 1's part of the verdict that is no closed form: gear B carries the demand at
    the end of the inertia phase after the torque phase (:func:`.theorem1.
    carries_after_inertia`), at (speed row, acceleration) points. Scanned inside the
    intervals where the closed-form part is feasible (the two together are check's verdict
    there)."""

    def __init__(self, c: Along) -> None:
        self.c = c

    def __call__(self, rows, accel) -> np.ndarray:
        c, rows = self.c, np.asarray(rows, int)
        sc = scenario(c.sh, c.veh, c.motor, c.speed[rows], accel=np.asarray(accel, float))
        w_out0, a_out, T_o = np.broadcast_arrays(sc.w_out0, sc.a_out, sc.T_o)
        return carries_after_inertia(c.sh, c.motor, c.veh.dTdt_max, w_out0, a_out, T_o,
                                     c.t_tr)


def _intervals(c: Along, lo: np.ndarray, hi: np.ndarray, verdict: _Verdicts) -> list:
    """Per speed the sorted intervals (a, b) of [lo, hi] between the roots, each with its
    kind: ``"blocked"`` (decided before the shift: a one-way element that would lock a
    gear, the motor over speed in gear A, a demand over 100 %), ``True``/``False``
    (:data:`CLOSED_FORM`: the verdict at the midpoint, constant on the interval) or
    ``"scan"``. Theorem 1's feasible closed-form intervals are ``"scan"`` (of
    :class:`_AfterInertia`): ``verdict`` there is its closed-form part (gear B at t_tr)."""
    roots = breakpoints(c)
    edges = []
    for r in range(c.speed.size):
        x = roots[r]
        eps = EDGE * (1 + abs(lo[r]) + abs(hi[r]))  # a root at an end (rounding) adds none
        x = x[np.isfinite(x) & (x - lo[r] > eps) & (hi[r] - x > eps)]
        edges.append(np.unique(np.concatenate(([lo[r], hi[r]], x))))
    rows = np.concatenate([np.full(len(e) - 1, r) for r, e in enumerate(edges)]).astype(int)
    mid = np.concatenate([0.5 * (e[:-1] + e[1:]) for e in edges])
    out: list[list] = [[] for _ in edges]
    if not len(rows):
        return out
    sc = scenario(c.sh, c.veh, c.motor, c.speed[rows], accel=mid)
    w0 = c.sh.consts["r_A"] * np.broadcast_to(sc.w_out0, rows.shape)
    locks = one_way_locks(c.sh, np.broadcast_to(sc.w_out0, rows.shape), sc.a_out)
    idle = first_lock(idle_locks(c.sh, np.broadcast_to(sc.w_out0, rows.shape), sc.a_out),
                      rows.shape)[0]
    blocked = locks["A"] | locks["B"] | idle | (w0 > c.motor.w_max) | (
        np.abs(sc.dtd) > 1 + DEMAND_SLACK)
    # the braking downshift is integrated (regen.forward_downshift): scanned, as in the C
    regen_closed = "regen" in CLOSED_FORM and not forward_downshift(c.sh)
    brakes = np.broadcast_to(braking(c.sh, sc.T_m0, sc.T_A0), rows.shape)
    closed = np.where(brakes, regen_closed, c.theorem in CLOSED_FORM)
    after_inertia = ~brakes & (c.theorem == "1")
    feasible = np.zeros(rows.size, bool)
    ask = ~blocked & closed
    feasible[ask] = verdict(rows[ask], mid[ask])
    i = 0
    for r, e in enumerate(edges):
        for j in range(len(e) - 1):
            kind = "blocked" if blocked[i] else bool(feasible[i]) if closed[i] else "scan"
            if kind is True and after_inertia[i]:
                kind = "scan"
            out[r].append((e[j], e[j + 1], kind))
            i += 1
    return out


@dataclass
class _Job:
    """One speed, one side: the extreme feasible acceleration towards ``dir``."""

    row: int
    dir: int  # +1 the largest acceleration, -1 the smallest
    tol: float  # m/s^2
    intervals: list  # (a, b, kind), ordered from the searched end inwards
    grid: np.ndarray  # the map's grid values at this speed (m/s^2)
    next: int = 0
    value: float = np.nan
    bracket: tuple | None = None  # (good, bad) to bisect

    def x_out(self) -> float:
        """The end of the current interval nearer the searched end."""
        a, b, _ = self.intervals[self.next]
        return b if self.dir > 0 else a

    def advance(self) -> bool:
        """Walk the closed-form and blocked intervals; True where a scan is due."""
        while self.next < len(self.intervals):
            kind = self.intervals[self.next][2]
            if kind == "scan":
                return True
            if kind is True:  # feasible throughout: the boundary is the root
                self.value = self.x_out()
                return False
            self.next += 1
        return False

    def scan(self) -> np.ndarray:
        """The interval's SCAN + 1 points and the grid's values inside it, from x_out."""
        a, b, _ = self.intervals[self.next]
        pts = a + (b - a) * np.arange(SCAN + 1) / SCAN  # the same points for either side
        pts[-1] = b
        pts = np.concatenate((pts, self.grid[(self.grid >= a) & (self.grid <= b)]))
        return pts[np.argsort(np.abs(pts - self.x_out()), kind="stable")]


def search(c: Along, jobs: list[_Job], verdict: _Verdicts) -> None:
    """The C's ``search`` for every job at once (their searched ends not feasible, the map
    says): intervals from the searched end inwards, the first with a feasible point decides;
    one batched verdict per round over every job's next scan, then the bisections."""
    pending = [j for j in jobs if j.advance()]
    while pending:
        scans = [j.scan() for j in pending]
        ok = verdict(np.concatenate([np.full(p.size, j.row) for j, p in zip(pending, scans)]),
                     np.concatenate(scans))
        k, still = 0, []
        for j, pts in zip(pending, scans):
            hit = np.flatnonzero(ok[k:k + pts.size])
            k += pts.size
            if hit.size:
                if hit[0] == 0:
                    j.value = pts[0]
                else:
                    j.bracket = (pts[hit[0]], pts[hit[0] - 1])
                continue
            j.next += 1
            if j.advance():
                still.append(j)
        pending = still
    _bisect([j for j in jobs if j.bracket is not None], verdict)


def _bisect(jobs: list[_Job], verdict: _Verdicts) -> None:
    """Refine every bracketed job to its tol at once, :data:`SPLIT` evenly spaced points of
    each bracket a round (where the verdict is integrated, a round costs about the slowest
    point, not the number of points), keeping the outermost feasible point and the next one
    outwards; the value on the feasible side."""
    if not jobs:
        return
    rows = np.array([j.row for j in jobs])
    good = np.array([j.bracket[0] for j in jobs])
    bad = np.array([j.bracket[1] for j in jobs])
    tol = np.array([j.tol for j in jobs])
    frac = np.arange(1, SPLIT + 1) / (SPLIT + 1)  # from bad (outwards) to good
    for _ in range(200):
        mid = 0.5 * (good + bad)
        act = np.flatnonzero((np.abs(bad - good) > tol) & (mid != good) & (mid != bad))
        if not act.size:
            break
        x = bad[act, None] + (good[act] - bad[act])[:, None] * frac
        f = verdict(np.repeat(rows[act], SPLIT), x.ravel()).reshape(x.shape)
        first = np.where(f.any(axis=1), f.argmax(axis=1), SPLIT)  # the outermost feasible
        n = np.arange(act.size)
        good[act] = np.column_stack((x, good[act]))[n, first]
        bad[act] = np.column_stack((bad[act], x))[n, first]
    for j, x in zip(jobs, good):
        j.value = float(x)


def boundary(sh: Shift, veh: Vehicle, motor: Motor, speed_kmh: np.ndarray,
             values: np.ndarray, axis: str, feasible: np.ndarray, t_tr: float = 0.2,
             max_sync_time: float | None = None, tol: float = 1e-4,
             transfer_profile: str = "rate-limited") -> dict:
    """The feasibility boundary per speed on the grid's range (``values`` on ``axis``,
    ``accel_mps2`` or ``dtd_percent``; ``feasible`` the map's verdicts, speeds x values): the
    largest and the smallest feasible value, to ``tol`` in the axis's unit where Theorem 2 or
    3 decides it, at the criterion's root (to rounding) where the regen shift or Theorem 1
    does. The demand axis is searched in the acceleration (the demand is affine in it,
    ``adapters.scenario``), as ``gearsym_max_dtd`` does.

    Returns arrays by speed: ``accel_max_mps2``, ``dtd_max_percent`` (the demand at that
    point), ``accel_min_mps2``, ``dtd_min_percent`` (nan where nothing is feasible) and
    ``max_at_range_end``, ``min_at_range_end`` (the limit lies beyond the range).
    """
    speed_kmh = np.asarray(speed_kmh, float)
    values = np.asarray(values, float)
    ok = np.asarray(feasible) == 1.0
    S = speed_kmh.size
    v = speed_kmh * KMH
    c = Along(sh, veh, motor, v, t_tr, driving_theorem(sh))
    demand = axis != "accel_mps2"
    if demand:
        vv, dd = np.repeat(v, values.size), np.tile(values * PERCENT, S)
        grid_a = np.asarray(scenario(sh, veh, motor, vv, dtd=dd).a, float).reshape(S, -1)
        slope = c.line("stuck_A", "T_m").q1 / c.avail("r_A")  # d dtd / d a
    else:
        grid_a = np.broadcast_to(values, (S, values.size))
        slope = np.ones(S)
    verdict = _Verdicts(c, max_sync_time, transfer_profile)
    verdict.memo.update(zip(zip(np.repeat(np.arange(S), values.size).tolist(),
                                grid_a.ravel().tolist()), ok.ravel().tolist()))
    a_ends = np.sort(grid_a[:, [0, -1]], axis=1)
    lo, hi = a_ends[:, 0], a_ends[:, 1]
    with np.errstate(divide="ignore"):
        tols = np.abs(tol * (PERCENT if demand else 1.0) / slope)
    sides = (("max", -1, 1), ("min", 0, -1))
    theorem1 = c.theorem == "1"  # closed form at t_tr, gear B after the inertia phase scanned
    ints = _intervals(c, lo, hi, _Verdicts(c, max_sync_time, transfer_profile, inertia=False)
                      if theorem1 else verdict)
    jobs: dict = {}
    for side, end, sign in sides:
        for r in np.flatnonzero(~ok[:, end]).tolist():
            d = sign * (-1 if slope[r] < 0 else 1)  # towards the searched end, in m/s^2
            jobs[side, r] = _Job(r, d, float(tols[r]), ints[r][::-1] if d > 0 else ints[r],
                                 grid_a[r])
    search(c, list(jobs.values()), _AfterInertia(c) if theorem1 else verdict)
    out: dict = {"speed_kmh": speed_kmh, "max_at_range_end": ok[:, -1].copy(),
                 "min_at_range_end": ok[:, 0].copy()}
    for side, end, _ in sides:
        a = np.array([grid_a[r, end] if ok[r, end] else jobs[side, r].value for r in range(S)])
        dtd = np.full(S, np.nan)
        found = np.isfinite(a)
        if found.any():
            dtd[found] = np.asarray(scenario(sh, veh, motor, v[found], accel=a[found]).dtd,
                                    float) / PERCENT
        if demand:
            dtd[ok[:, end]] = values[end]
        out[f"accel_{side}_mps2"], out[f"dtd_{side}_percent"] = a, dtd
    return out
