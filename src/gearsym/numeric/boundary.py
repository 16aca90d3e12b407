"""The feasibility boundary per speed (for a TCU), searched as the C boundary searches it.

At a fixed speed every closed-form criterion of ``check``'s verdict is affine in the
acceleration a (Definition 1's wheel load ``T_o = T_v + m r_w a_r``, the C-form outputs
``stuck_A``, ``stuck_B``, ``theorem1`` with the exact gains SymPy derived, ``cform.*_affine``),
or a product of two such lines (the motor power ``P_m = w_in T_m`` at the end of Theorem 1's
torque phase, Eq:Pttr). Their roots split the searched range into intervals on which that
part of the verdict is constant:

- where the motor brakes (the regen shift) or Theorem 1 decides, the verdict is constant on
  the interval: one verdict at its midpoint decides it and the boundary is the root itself;
- where Theorem 2 (the speed phase and the transfer, integrated) or Theorem 3 (the first root
  of Eq:thm3adapt, or the held-torque phase) decides, :data:`SCAN` + 1 evenly spaced points
  are scanned from the searched end inwards (with the map's own grid values inside the
  interval) and the first change of verdict is bisected to ``tol`` (a bracketed root);
- where ``check`` decides before the shift (a demand over 100 %), nothing is feasible.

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
from .check import theorem_for
from .types import Motor, Scenario, Shift
from .vehicle import Vehicle

SCAN = 64  # samples per interval where Theorem 2 or 3 decides (GEARSYM_SCAN in the C)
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


#: Every closed-form criterion of the verdict, as roots in the acceleration (by speed). Add a
#: criterion here (and to ``breakpoints`` in gearsym_boundary.c) when the verdict gains one.
CRITERIA: tuple[Callable[[Along], Iterator[np.ndarray]], ...] = (
    _gear_A, _off_going, _gear_B, _theorem1_end)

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
@dataclass
class _Job:
    """One speed, one side: the extreme feasible acceleration towards ``dir``."""

    row: int
    dir: int  # +1 the largest acceleration, -1 the smallest
    tol: float  # m/s^2
    intervals: list  # (x_out, x_in, kind) from the searched end inwards
    grid: tuple  # (accelerations, feasible) of the map's grid at this speed
    next: int = 0
    value: float = np.nan
    bracket: tuple | None = None  # (good, bad) to bisect


def _verdict(c: Along, rows: np.ndarray, accel: np.ndarray, max_sync: float | None
             ) -> np.ndarray:
    from .envelope import verdicts

    if not len(rows):
        return np.zeros(0, bool)
    cells = verdicts(c.sh, c.veh, c.motor, c.speed[rows], accel=accel, t_tr=c.t_tr,
                     max_sync_time=max_sync, figures=False)
    return cells.feasible == 1.0


def _intervals(c: Along, lo: np.ndarray, hi: np.ndarray, max_sync: float | None) -> list:
    """Per speed the sorted intervals of [lo, hi] between the roots, each with its kind:
    ``"blocked"`` (decided before the shift), ``True``/``False`` (regen or Theorem 1: the
    verdict at the midpoint, constant on it) or ``"scan"`` (Theorems 2 and 3)."""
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
    blocked = (w0 > c.motor.w_max) | (np.abs(sc.dtd) > 1 + DEMAND_SLACK)
    closed = np.where(sc.T_m0 < 0, "regen" in CLOSED_FORM, c.theorem in CLOSED_FORM)
    feasible = _verdict(c, rows, mid, max_sync)
    i = 0
    for r, e in enumerate(edges):
        for j in range(len(e) - 1):
            kind = ("blocked" if blocked[i] else bool(feasible[i]) if closed[i] else "scan")
            out[r].append((e[j], e[j + 1], kind))
            i += 1
    return out


def _advance(job: _Job) -> bool:
    """Walk the job's closed-form intervals from where it stands; True where a scan is due."""
    while job.next < len(job.intervals):
        x_out, _, kind = job.intervals[job.next]
        if kind == "scan":
            return True
        if kind is True:
            job.value = x_out
            return False
        job.next += 1
    return False


def _scan_points(job: _Job) -> tuple[np.ndarray, np.ndarray]:
    """The scan of the job's interval from x_out inwards, with the grid's values inside it:
    (points ordered from x_out, mask of the points whose verdict the grid already gives)."""
    x_out, x_in, _ = job.intervals[job.next]
    scan = x_out + (x_in - x_out) * np.arange(SCAN + 1) / SCAN
    scan[-1] = x_in
    ga, _ = job.grid
    inside = ga[(ga - min(x_out, x_in) >= 0) & (max(x_out, x_in) - ga >= 0)]
    pts = np.concatenate((scan, inside))
    known = np.concatenate((np.zeros(scan.size, bool), np.ones(inside.size, bool)))
    order = np.argsort(np.abs(pts - x_out), kind="stable")
    return pts[order], known[order]


def search(c: Along, lo: np.ndarray, hi: np.ndarray, dirs: np.ndarray, tols: np.ndarray,
           grids: list, max_sync: float | None = None) -> np.ndarray:
    """The extreme feasible acceleration per speed in [lo, hi] towards ``dirs`` (+1 the
    largest, -1 the smallest; nan where nothing is feasible), assuming the searched end
    itself is not feasible (the caller knows it from the map): the C's ``search``."""
    ints = _intervals(c, lo, hi, max_sync)
    jobs = []
    for r in range(c.speed.size):
        # from the searched end inwards, x_out the end nearer to it
        seq = ([(b, a, k) for a, b, k in ints[r][::-1]] if dirs[r] > 0 else ints[r])
        jobs.append(_Job(r, int(dirs[r]), float(tols[r]), seq, grids[r]))
    pending = [j for j in jobs if _advance(j)]
    while pending:  # one interval per job and round, all scanned in one batch
        scans = [_scan_points(j) for j in pending]
        ga_of = {id(j): dict(zip(*j.grid)) for j in pending}
        todo_rows, todo_x = [], []
        for j, (pts, known) in zip(pending, scans):
            todo_rows += [j.row] * int((~known).sum())
            todo_x += list(pts[~known])
        f = _verdict(c, np.array(todo_rows, int), np.array(todo_x, float), max_sync)
        k = 0
        still = []
        for j, (pts, known) in zip(pending, scans):
            ok = np.empty(pts.size, bool)
            n = int((~known).sum())
            ok[~known] = f[k:k + n]
            k += n
            ok[known] = [ga_of[id(j)][x] for x in pts[known]]
            hit = np.flatnonzero(ok)
            if hit.size:
                if hit[0] == 0:
                    j.value = pts[0]
                else:
                    j.bracket = (pts[hit[0]], pts[hit[0] - 1])
                continue
            j.next += 1
            if _advance(j):
                still.append(j)
        pending = still
    _bisect(c, [j for j in jobs if j.bracket is not None], max_sync)
    return np.array([j.value for j in jobs])


def _bisect(c: Along, jobs: list, max_sync: float | None) -> None:
    """Bisect every bracketed job to its tol at once; the value on the feasible side."""
    if not jobs:
        return
    rows = np.array([j.row for j in jobs])
    good = np.array([j.bracket[0] for j in jobs])
    bad = np.array([j.bracket[1] for j in jobs])
    tol = np.array([j.tol for j in jobs])
    for _ in range(200):
        act = np.abs(bad - good) > tol
        mid = 0.5 * (good + bad)
        act &= (mid != good) & (mid != bad)
        if not act.any():
            break
        f = _verdict(c, rows[act], mid[act], max_sync)
        g, b = good[act], bad[act]
        good[act], bad[act] = np.where(f, mid[act], g), np.where(f, b, mid[act])
    for j, x in zip(jobs, good):
        j.value = x


def boundary(sh: Shift, veh: Vehicle, motor: Motor, speed_kmh: np.ndarray,
             values: np.ndarray, axis: str, feasible: np.ndarray, t_tr: float = 0.2,
             max_sync_time: float | None = None, tol: float = 1e-4) -> dict:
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
    c = Along(sh, veh, motor, v, t_tr, theorem_for(sh, Scenario(*(
        1.0 for _ in Scenario.__dataclass_fields__))))
    demand = axis != "accel_mps2"
    if demand:
        vv, dd = np.repeat(v, values.size), np.tile(values * PERCENT, S)
        grid_a = np.asarray(scenario(sh, veh, motor, vv, dtd=dd).a, float).reshape(S, -1)
        T = c.line("stuck_A", "T_m")
        slope = T.q1 / c.avail("r_A")  # d dtd / d a
    else:
        grid_a = np.broadcast_to(values, (S, values.size))
        slope = np.ones(S)
    a_ends = np.sort(grid_a[:, [0, -1]], axis=1)
    lo, hi = a_ends[:, 0], a_ends[:, 1]
    grids = [(grid_a[r], ok[r]) for r in range(S)]
    unit = PERCENT if demand else 1.0
    with np.errstate(divide="ignore"):
        tols = np.abs(tol * unit / slope)
    out: dict = {"speed_kmh": speed_kmh, "max_at_range_end": ok[:, -1].copy(),
                 "min_at_range_end": ok[:, 0].copy()}
    for side, end, at_end in (("max", -1, ok[:, -1]), ("min", 0, ok[:, 0])):
        dirs = (1 if side == "max" else -1) * np.where(slope < 0, -1, 1)
        rows = np.flatnonzero(~at_end)
        a = np.full(S, np.nan)
        a[at_end] = grid_a[at_end, end]
        if len(rows):
            sub = Along(sh, veh, motor, v[rows], t_tr, c.theorem)
            a[rows] = search(sub, lo[rows], hi[rows], dirs[rows], tols[rows],
                             [grids[r] for r in rows], max_sync_time)
        dtd = np.full(S, np.nan)
        found = np.isfinite(a)
        if found.any():
            dtd[found] = np.asarray(scenario(sh, veh, motor, v[found], accel=a[found]).dtd,
                                    float) / PERCENT
        if demand:
            dtd[at_end] = values[end]
        out[f"accel_{side}_mps2"], out[f"dtd_{side}_percent"] = a, dtd
    return out
