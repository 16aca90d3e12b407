"""The Python API of the numeric path: ``check``, ``map``, ``boundary``, ``sweep`` and
``trajectory``.

The same answers as ``gearsym check``, ``gearsym map`` and ``gearsym sweep`` (the verdict's
``to_dict()`` is exactly the JSON of ``check``). No SymPy is imported here: a built-in or a
``gearsym derive`` folder runs on the generated modules alone.
"""

from __future__ import annotations

import itertools
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .builtins import BUILTINS
from .errors import GearsymError
from .jsonable import jsonable

Range = str | tuple[float, float, int] | Sequence[float] | np.ndarray


def range_values(r: Range, option: str, bounds: tuple[float, float, str] | None = None
                 ) -> np.ndarray:
    """A grid axis from ``"LO:HI:N"``, ``(LO, HI, N)`` (N an integer) or a list of values:
    at most :data:`gearsym.validate.MAX_AXIS_POINTS` values (checked before anything is
    allocated), each within ``bounds`` (lowest, highest, unit) if given."""
    from .numeric.envelope import parse_range
    from .validate import MAX_AXIS_POINTS

    if isinstance(r, tuple) and len(r) == 3:
        if isinstance(r[2], bool) or not isinstance(r[2], (int, np.integer)):
            raise GearsymError(f"{option} {r!r}: a 3-tuple is (LO, HI, N) with N a whole "
                               "number; give explicit values as a list.")
        r = f"{r[0]}:{r[1]}:{r[2]}"
    if isinstance(r, str):
        parts = r.split(":")
        if len(parts) == 3 and parts[2].strip().lstrip("+").isdigit() \
                and int(parts[2]) > MAX_AXIS_POINTS:
            raise GearsymError(f"{option} {r!r}: {int(parts[2])} points; at most "
                               f"{MAX_AXIS_POINTS} per axis.")
        a = parse_range(r, option)
    else:
        if isinstance(r, (bytes, Mapping)) or not isinstance(r, (Sequence, np.ndarray)):
            raise GearsymError(f"{option} {r!r}: expected LO:HI:N, (LO, HI, N) or a list of "
                               "finite numbers.")
        if len(r) > MAX_AXIS_POINTS:
            raise GearsymError(f"{option}: {len(r)} values; at most {MAX_AXIS_POINTS} per "
                               "axis.")
        try:
            a = np.atleast_1d(np.asarray(r, dtype=float))
        except (TypeError, ValueError):
            raise GearsymError(f"{option} {r!r}: expected a list of finite numbers.") from None
        if a.ndim != 1 or not len(a) or not np.isfinite(a).all():
            raise GearsymError(f"{option} {r!r}: expected LO:HI:N or a list of finite "
                               "numbers.")
    if bounds is not None:
        from .validate import in_range

        for x in (a.min(), a.max()):
            in_range(option, float(x), bounds)
    return a


def _grid_size(speeds: np.ndarray, values: np.ndarray) -> None:
    from .validate import MAX_GRID_POINTS

    n = len(speeds) * len(values)
    if n > MAX_GRID_POINTS:
        raise GearsymError(f"a grid of {len(speeds)} speeds x {len(values)} values is {n} "
                           f"points; at most {MAX_GRID_POINTS} per map.")


def _params(params) -> dict[str, float]:
    """``params`` as a dict of name -> finite number, or an error naming the argument."""
    if params is None:
        return {}
    if not isinstance(params, Mapping):
        raise GearsymError(f"params {params!r}: expected a mapping of parameter names to "
                           "numbers, e.g. {'I_m': 0.3}.")
    out = {}
    for k, v in params.items():
        if not isinstance(k, str):
            raise GearsymError(f"params: key {k!r} is not a parameter name (a string).")
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise GearsymError(f"params {k!r}: {v!r} is not a number.")
        try:
            x = float(v)
        except OverflowError:
            raise GearsymError(f"params {k!r}: {v!r} is too large for a number.") from None
        if x != x or abs(x) == float("inf"):
            raise GearsymError(f"params {k!r}: {v!r} is not finite.")
        out[k] = x
    return out


def _arguments(arch, shift, vehicle) -> None:
    import os

    from .numeric.vehicle import Vehicle

    if not isinstance(arch, (str, os.PathLike)):
        raise GearsymError(f"arch {arch!r}: expected a built-in name, a topology file or a "
                           "`gearsym derive` folder (a string).")
    if not isinstance(shift, str):
        raise GearsymError(f"shift {shift!r}: expected 'up', 'down', 'all' or 'A:B'.")
    if vehicle is not None and not isinstance(vehicle, (str, os.PathLike, Vehicle)):
        raise GearsymError(f"vehicle {vehicle!r}: expected a vehicle file's path or a "
                           "gearsym.numeric.vehicle.Vehicle.")


def _number(name: str, x, bounds: tuple[float, float, str]) -> float:
    from .validate import in_range

    if isinstance(x, (np.integer, np.floating)):
        x = float(x)
    return in_range(name, x, bounds)


def architecture_name(arch: str, module_name: str) -> str:
    """The ``architecture`` of the JSON: the built-in's name, else the topology's name."""
    return arch if arch in BUILTINS else module_name


def _setup(arch, shift, speed_kmh, accel, dtd, transfer_time, vehicle, params):
    from .numeric.setup import setup
    from .validate import ACCEL_MPS2, DTD_PERCENT, SPEED_KMH, TRANSFER_TIME_S

    _arguments(arch, shift, vehicle)
    speed_kmh = _number("speed_kmh", speed_kmh, SPEED_KMH)
    transfer_time = _number("transfer_time", transfer_time, TRANSFER_TIME_S)
    if (accel is None) == (dtd is None):
        raise GearsymError("give exactly one of accel (m/s^2) and dtd (percent).")
    accel = None if accel is None else _number("accel", accel, ACCEL_MPS2)
    dtd = None if dtd is None else _number("dtd", dtd, DTD_PERCENT)
    return setup(arch, shift, speed_kmh, accel=accel, dtd_percent=dtd,
                 params=_params(params), vehicle=vehicle)


def _max_sync(max_sync_time) -> float | None:
    from .validate import SYNC_TIME_S

    return None if max_sync_time is None else _number("max_sync_time", max_sync_time,
                                                       SYNC_TIME_S)


def check(arch: str, shift: str, *, speed_kmh: float, accel: float | None = None,
          dtd: float | None = None, transfer_time: float = 0.2, vehicle=None,
          params: Mapping[str, float] | None = None,
          max_sync_time: float | None = None, transfer_profile: str = "rate-limited",
          method: str = "theorem", least_jerk: bool = False,
          jerk_budget: float | None = None, certify: bool = False):
    """Whether a no-jerk gearshift is possible, and which theorem decides it (``gearsym
    check``; Theorems 1-3 of the paper, Eq:Pttr, Eq:Th2E1-Eq:Th2T2, Eq:thm3adapt).

    ``method``: ``"theorem"`` (default), ``"ocp"`` (the optimal-control oracle of
    :mod:`gearsym.numeric.ocp` decides, the theorem's verdict beside it) or ``"auto"`` (the
    oracle only where no theorem gives a verdict); needs the ``gearsym[ocp]`` extra.

    ``arch``: a built-in name, a topology file or a ``gearsym derive`` folder; ``shift``:
    ``up``, ``down`` or ``A:B``; ``accel`` in m/s^2 or ``dtd`` in percent; ``params``
    overrides topology, vehicle and motor parameters by name (SI, ``n_max`` in rpm);
    ``vehicle`` a vehicle file or :class:`gearsym.numeric.vehicle.Vehicle`. Returns a
    :class:`gearsym.numeric.types.Verdict`: ``feasible`` (True, False or None for no verdict),
    ``theorem``, ``reason``, ``values``; ``to_dict()`` is the JSON of ``check``.
    ``transfer_profile``: Theorem 2's torque transfer inside ``transfer_time``, the best
    admissible one (``"rate-limited"``) or the paper's linear ramp (``"linear"``).
    ``least_jerk``: also ``least_jerk_mps3`` (0 where feasible, by construction; elsewhere
    the least peak vehicle jerk the oracle finds, a local optimum; ``gearsym[ocp]``);
    ``jerk_budget`` (m/s^3, implies it): ``jerk_budget_met``.
    ``certify``: replay the verdict's witness (``Verdict.witness``) with the forward hybrid
    simulation and add ``certified`` and ``certification`` to its values (docs/certify.md).
    """
    from .numeric.check import check as run

    max_sync_time = _max_sync(max_sync_time)
    s = _setup(arch, shift, speed_kmh, accel, dtd, transfer_time, vehicle, params)
    _profile_check(transfer_profile)
    v = run(s.shift, s.scenario, s.motor, float(transfer_time), s.vehicle.dTdt_max,
            max_sync_time, transfer_profile)
    v.architecture = architecture_name(arch, s.shift.arch)
    if method != "theorem":
        from .numeric.ocp import decide

        v = decide(s.shift, s.scenario, s.motor, v, method, transfer_time,
                   s.vehicle.dTdt_max, max_sync_time)
    if least_jerk or jerk_budget is not None:
        from .numeric.least_jerk import attach

        attach(v, s, float(transfer_time), max_sync_time, jerk_budget)
    if certify:
        from .numeric.certify import attach as certify_attach

        certify_attach(v, s)
    v.parameters = s.parameters()
    return v


def trajectory(arch: str, shift: str, *, speed_kmh: float, accel: float,
               transfer_time: float = 0.2, vehicle=None,
               params: Mapping[str, float] | None = None):
    """The no-jerk trajectory of one shift that the deciding theorem's proof constructs
    (``gearsym trajectory``; the paper's section 3.2 and Figures T01-T07): phase by phase,
    motor torque, speed and power and the element torques. Returns a
    :class:`gearsym.numeric.trajectory.Trajectory`: ``columns()`` (the CSV), ``summary()``
    (peaks, ``feasible``: the motor never saturates) and ``figure()``. Its time ``t`` starts
    0.05 s before the shift, in gear A, as the paper's figures do."""
    from .numeric import trajectory as traj

    s = _setup(arch, shift, speed_kmh, accel, None, transfer_time, vehicle, params)
    return traj.for_setup(s.shift, s.scenario, s.motor, transfer_time, s.vehicle.dTdt_max)


@dataclass(frozen=True)
class ShiftMap:
    """The verdict of ``check`` on a grid speed x acceleration (or demand) for one shift.

    ``m[name]`` is one NumPy array of shape (speeds, values) per field: ``feasible`` (1.0,
    0.0, nan for no verdict), ``theorem``, ``binding`` (the deciding limit), ``margin`` (its
    distance in ``margin_unit``, > 0 on the feasible side) and the theorem's figures
    (``fields`` holds the text fields as int8 codes, to keep large maps small).
    """

    architecture: str
    shift: str
    speed_kmh: np.ndarray
    axis: str  # "accel_mps2" or "dtd_percent"
    values: np.ndarray
    fields: dict[str, np.ndarray]
    paper_vehicle: bool = False
    boundary: dict | None = None
    upshift: bool = True
    parameters: dict | None = None  # what the map used (Setup.parameters)

    def __getitem__(self, name: str) -> np.ndarray:
        from .numeric.envelope import CODES, decode

        return decode(name, self.fields[name]) if name in CODES else self.fields[name]

    @property
    def feasible(self) -> np.ndarray:
        return self.fields["feasible"]

    @property
    def coverage(self) -> float:
        """The fraction of the grid's points where a no-jerk shift is feasible."""
        return float(np.mean(self.fields["feasible"] == 1.0))

    def to_dict(self) -> dict:
        """The JSON of ``gearsym map`` (grids indexed [speed][value]; null = no verdict)."""
        f = {k: self[k] for k in self.fields}
        feasible = np.where(np.isnan(f["feasible"]), None, f["feasible"] == 1.0)
        other = "dtd_percent" if self.axis == "accel_mps2" else "accel_mps2"
        out = {"architecture": self.architecture, "shift": self.shift,
               "speed_kmh": self.speed_kmh, self.axis: self.values,
               "feasible": feasible.tolist(), "theorem": f["theorem"], "binding": f["binding"],
               "margin": f["margin"], "margin_unit": f["margin_unit"], other: f[other],
               "coverage": self.coverage}
        for k in ("motor_torque_Nm", "required_power_W", "power_limit_W",
                  "delta_m_max_rad_s", "delta_m_required_rad_s", "delta_s_rad_s",
                  "sync_time_s", "transfer_start_s", "transfer_duration_s", "shift_end_s",
                  "inertia_duration_s"):
            if np.isfinite(f[k]).any():
                out[k] = f[k]
        for k in ("least_jerk_mps3", "least_jerk_cpu_s", "least_jerk_demand_restored",
                  "jerk_budget_met"):
            if k in f:  # map --least-jerk / --jerk-budget (issue 16.3)
                out[k] = (f[k] if k in ("least_jerk_mps3", "least_jerk_cpu_s") else np.where(
                    np.isnan(f[k]), None, f[k] == 1.0).tolist())
        if self.boundary is not None:
            out["boundary"] = self.boundary
        if self.parameters is not None:
            out["parameters"] = self.parameters
        return jsonable(out)

    def figure(self, title: str | None = None):
        """The map as a matplotlib figure (what ``map --out`` saves: regions shaded by the
        deciding limit, each colour in the legend, the boundary; needs ``gearsym[plots]``)."""
        from .paper.map_figure import map_figure

        return map_figure(self, title)

    def to_rows(self) -> list[dict]:
        """A row per point (speed-major): the table that ``--out`` writes as CSV."""
        f = {k: self[k] for k in self.fields}
        keys = ("theorem", "binding", "margin", "margin_unit", "accel_mps2", "dtd_percent",
                "motor_torque_Nm", "required_power_W", "power_limit_W", "delta_m_max_rad_s",
                "delta_m_required_rad_s", "delta_s_rad_s", "sync_time_s", "transfer_start_s",
                "transfer_duration_s", "shift_end_s", "inertia_duration_s")
        keys += tuple(k for k in ("least_jerk_mps3", "least_jerk_demand_restored",
                                  "jerk_budget_met") if k in f)
        rows = []
        for i, v in enumerate(self.speed_kmh):
            for j in range(len(self.values)):
                fe = f["feasible"][i, j]
                row = {"shift": self.shift, "speed_kmh": float(v),
                       "feasible": None if fe != fe else bool(fe == 1.0)}
                for k in keys:
                    x = f[k][i, j]
                    row[k] = x.item() if isinstance(x, np.generic) else x
                rows.append(row)
        return jsonable(rows)


class Progress:
    """A progress bar on stderr, shown once the work has run for more than a second."""

    def __init__(self, label: str, enabled: bool):
        import time

        self.label, self.enabled, self.t0, self.shown = label, enabled, time.monotonic(), False
        self.ended = False
        self._time = time.monotonic

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or (not self.shown and self._time() - self.t0 < 1.0 and
                                done < total):
            return
        if not self.shown and done >= total:
            return
        self.shown = True
        width = 30
        k = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{self.label} [{'#' * k}{'.' * (width - k)}] {done}/{total}")
        if done >= total:
            self.ended = True
            sys.stderr.write("\n")
        sys.stderr.flush()

    def end(self) -> None:
        """End the bar's line early (before a message)."""
        if self.shown and not self.ended:
            self.ended = True
            sys.stderr.write("\n")
            sys.stderr.flush()


def _shifts(module, shift: str, params: Mapping[str, float] | None) -> list[str]:
    """``[shift]``, or for ``"all"`` every shift made in motion (no reverse to forward)."""
    if shift != "all":
        return [shift]
    from .numeric.adapters import in_motion
    from .numeric.setup import split_overrides

    topo, _ = split_overrides(params or {}, module.PARAMETERS)
    return in_motion(module, topo)


def map(arch: str, shift: str, *, speed_kmh: Range, accel: Range | None = None,
        dtd: Range | None = None, transfer_time: float = 0.2, vehicle=None,
        params: Mapping[str, float] | None = None, max_sync_time: float | None = None,
        boundary: bool = True, progress: bool = False,
        figures: bool = True,
        transfer_profile: str = "rate-limited", least_jerk: bool = False,
        jerk_budget: float | None = None) -> ShiftMap | dict[str, ShiftMap]:
    """``check`` on every point of the grid ``speed_kmh`` x ``accel`` (m/s^2) or ``dtd``
    (percent), each ``"LO:HI:N"``, ``(LO, HI, N)`` or a list of values. ``shift="all"`` maps
    every single-transition shift and returns ``{shift: ShiftMap}``. With ``boundary`` each
    map carries :func:`boundary`'s curves; without ``figures`` Theorem 2's smallest
    sufficient Delta_M is not refined (same verdicts, faster: what a sweep needs).
    ``least_jerk`` adds the field ``least_jerk_mps3`` (0 where feasible, the oracle's local
    optimum elsewhere, nan where it found none; :mod:`gearsym.numeric.least_jerk`, the
    ``gearsym[ocp]`` extra) and ``jerk_budget`` (m/s^3, implies it) ``jerk_budget_met``."""
    from .numeric.envelope import grid_verdicts
    from .numeric.loader import load_module
    from .validate import ACCEL_MPS2, DTD_PERCENT, SPEED_KMH

    if (accel is None) == (dtd is None):
        raise GearsymError("give exactly one of accel (m/s^2) and dtd (percent).")
    _arguments(arch, shift, vehicle)
    params = _params(params)
    speeds = range_values(speed_kmh, "--speed", SPEED_KMH)
    axis = "accel_mps2" if accel is not None else "dtd_percent"
    values = (range_values(accel, "--accel", ACCEL_MPS2) if accel is not None
              else range_values(dtd, "--dtd", DTD_PERCENT))
    _grid_size(speeds, values)
    _setup_checks(transfer_time)
    _profile_check(transfer_profile)
    max_sync_time = _max_sync(max_sync_time)
    if jerk_budget is not None:
        from .numeric.least_jerk import check_budget

        jerk_budget = check_budget(jerk_budget)
    names = _shifts(load_module(arch), shift, params)
    maps = {}
    for name in names:
        s = _setup(arch, name, float(speeds[0]), 0.0, None, transfer_time, vehicle, params)
        bar = Progress(f"map {s.shift.name}", progress)
        try:
            f = grid_verdicts(s.shift, s.vehicle, s.motor, speeds, values, axis,
                              transfer_time, max_sync_time, bar, figures, transfer_profile)
        except BaseException:  # Ctrl-C, or an error: its message starts on a line of its own
            bar.end()
            raise
        if least_jerk or jerk_budget is not None:
            f.update(_least_jerk_fields(s, speeds, values, axis, f, transfer_time,
                                        max_sync_time, progress, jerk_budget))
        b = (_boundary(s, speeds, values, axis, f, transfer_time, max_sync_time,
                       profile=transfer_profile) if boundary else None)
        maps[s.shift.name] = ShiftMap(architecture_name(arch, s.shift.arch), s.shift.name,
                                      speeds, axis, values, f,
                                      vehicle is None and s.vehicle.name == "paper"
                                      and not _vehicle_params(params), b, s.shift.upshift,
                                      s.parameters())
    return maps if shift == "all" else next(iter(maps.values()))


def _least_jerk_fields(s, speeds, values, axis, f, t_tr, max_sync, progress,
                       budget) -> dict:
    """The least jerk on a map's grid (issue 16.3), with its own progress bar."""
    from .numeric.least_jerk import grid_least_jerk
    from .numeric.ocp import casadi

    if not (f["feasible"] == 1.0).all():
        casadi()  # a clear message when the extra is not installed
    bar = Progress(f"least jerk {s.shift.name}", progress)
    try:
        return grid_least_jerk(s.shift, s.vehicle, s.motor, speeds, values, axis,
                               f["feasible"], t_tr, max_sync, bar, budget)
    except BaseException:
        bar.end()
        raise


def _vehicle_params(params) -> bool:
    from .numeric.vehicle import KEYS

    return any(k in KEYS for k in (params or {}))


def _profile_check(profile) -> None:
    from .numeric.types import TRANSFER_PROFILES as PROFILES

    if profile not in PROFILES:
        raise GearsymError(f"--transfer-profile {profile!r}: expected one of "
                           f"{', '.join(PROFILES)}.")


def _setup_checks(transfer_time) -> None:
    from .validate import TRANSFER_TIME_S

    _number("--transfer-time", transfer_time, TRANSFER_TIME_S)


def boundary(arch: str, shift: str, *, speed_kmh: Range, accel: Range | None = None,
             dtd: Range | None = None, transfer_time: float = 0.2, vehicle=None,
             params: Mapping[str, float] | None = None, max_sync_time: float | None = None,
             tol: float = 1e-3, transfer_profile: str = "rate-limited") -> dict | dict[str, dict]:
    """The feasibility boundary for a TCU: for each speed, the largest acceleration (and the
    driver demand there) at which a no-jerk shift is feasible, and the smallest (the most
    negative, braking), on the ``accel`` (or ``dtd``) range: split at the roots of the
    verdict's affine criteria, exact where the regen shift or Theorem 1 decides (but where
    gear B after Theorem 1's inertia phase binds), scanned and bisected to ``tol`` (m/s^2 or
    percent) where Theorem 2 or 3 (or that phase) does, whatever the grid's
    step (:mod:`gearsym.numeric.boundary`, as ``gearsym_boundary.c``). ``nan`` where no
    point of the range is feasible; a value at the range's end means the range did not reach
    the limit."""
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol < 1e6:
        raise GearsymError(f"tol {tol!r}: must be a positive number (m/s^2 or percent).")
    m = map(arch, shift, speed_kmh=speed_kmh, accel=accel, dtd=dtd,
            transfer_time=transfer_time, vehicle=vehicle, params=params,
            max_sync_time=max_sync_time, boundary=False, transfer_profile=transfer_profile)
    maps = m if isinstance(m, dict) else {m.shift: m}
    out = {}
    for name, sm in maps.items():
        s = _setup(arch, name, float(sm.speed_kmh[0]), 0.0, None, transfer_time, vehicle,
                   params)
        out[name] = _boundary(s, sm.speed_kmh, sm.values, sm.axis, sm.fields, transfer_time,
                              max_sync_time, tol, transfer_profile)
    return out if isinstance(m, dict) else out[m.shift]


def _boundary(s, speeds, values, axis, fields, t_tr, max_sync, tol: float = 1e-3,
              profile: str = "rate-limited") -> dict:
    from .numeric.envelope import boundary_search

    return boundary_search(s.shift, s.vehicle, s.motor, speeds, values, axis,
                           fields["feasible"], t_tr, max_sync, tol, profile)


# ---------------------------------------------------------------- sweep
def sweep_designs(vary: Mapping[str, Range]) -> list[dict[str, float]]:
    """Every combination of the varied parameters' values."""
    axes = {name: range_values(r, f"--vary {name}") for name, r in vary.items()}
    return [dict(zip(axes, (float(x) for x in combo)))
            for combo in itertools.product(*axes.values())]


def _design(arch, shift, speeds, values, axis, transfer_time, vehicle, params, design,
            max_sync_time, transfer_profile: str = "rate-limited") -> dict:
    """Coverage of one design (runs on a Dask worker). Bad input comes back as
    ``{"error": message}``, raised by the client, so no worker prints a traceback."""
    kw = {"accel" if axis == "accel_mps2" else "dtd": values}
    try:
        maps = map(arch, shift, speed_kmh=speeds, transfer_time=transfer_time,
                   vehicle=vehicle, params={**(params or {}), **design},
                   max_sync_time=max_sync_time, boundary=False, figures=False,
                   transfer_profile=transfer_profile, **kw)
    except GearsymError as exc:
        return {"params": design, "error": str(exc)}
    maps = maps if isinstance(maps, dict) else {maps.shift: maps}
    per = {k: m.coverage for k, m in maps.items()}
    return {"params": design, "coverage": float(np.mean(list(per.values()))),
            "coverage_by_shift": per}


def sweep(arch: str, shift: str, *, vary: Mapping[str, Range], speed_kmh: Range,
          accel: Range | None = None, dtd: Range | None = None, transfer_time: float = 0.2,
          vehicle=None, params: Mapping[str, float] | None = None,
          max_sync_time: float | None = None, scheduler: str | None = None,
          workers: int | None = None, progress: bool = False,
          transfer_profile: str = "rate-limited") -> dict:
    """A map for every combination of ``vary`` (``{NAME: "LO:HI:N" | (LO, HI, N) | values}``,
    topology, vehicle or motor parameters) and each design's coverage, ranked (highest
    first). By default the designs run on a local Dask cluster of threads in this process
    (``gearsym[sweep]``; a script needs no ``if __name__ == "__main__":`` guard), or one after
    the other without Dask where it is not installed; ``workers=N`` runs them on a local
    Dask cluster of N worker processes (a script that starts one needs the guard, as every
    ``multiprocessing`` program does; ``workers=1`` without Dask runs here), ``scheduler``
    (``tcp://HOST:PORT``) on that Dask cluster. The result is the same either way."""
    from .numeric.loader import load_module
    from .numeric.setup import split_overrides
    from .validate import ACCEL_MPS2, DTD_PERCENT, MAX_DESIGNS, SPEED_KMH

    if not isinstance(vary, Mapping) or not vary:
        raise GearsymError("--vary: give at least one NAME=LO:HI:N (vary: a mapping of "
                           "names to ranges).")
    if (accel is None) == (dtd is None):
        raise GearsymError("give exactly one of accel (m/s^2) and dtd (percent).")
    if workers is not None and (isinstance(workers, bool) or not isinstance(
            workers, (int, np.integer)) or not 1 <= workers <= 256):
        raise GearsymError(f"workers {workers!r}: must be a whole number from 1 to 256.")
    if scheduler is not None:
        from .dask_client import scheduler_address

        scheduler_address(scheduler)
    _arguments(arch, shift, vehicle)
    params = _params(params)
    both = sorted(set(vary) & set(params))
    if both:
        raise GearsymError(f"--vary and --set both give {', '.join(both)}: a parameter is "
                           "either varied or set, not both.")
    module = load_module(arch)
    from .errors import did_you_mean
    from .numeric.vehicle import KEYS

    for name in vary:
        if name not in module.PARAMETERS and name not in KEYS:
            raise GearsymError(
                f"--vary {name!r}: unknown name{did_you_mean(name, [*module.PARAMETERS, *KEYS])}"
                f"; topology parameters: {', '.join(module.PARAMETERS)}; vehicle and motor: "
                f"{', '.join(KEYS)}.")
    split_overrides({k: 0.0 for k in vary}, module.PARAMETERS, "--vary")
    if (scheduler is not None or (workers or 1) > 1) and not _have_dask():
        raise GearsymError(("--scheduler" if scheduler is not None else f"--workers {workers}")
                           + " runs on Dask distributed, which is not installed: pip install "
                           "'gearsym[sweep]' (without it a sweep runs in this process: leave "
                           "out --scheduler and --workers).")
    axes = {name: range_values(r, f"--vary {name}") for name, r in vary.items()}
    count = int(np.prod([float(len(a)) for a in axes.values()]))
    if count > MAX_DESIGNS:
        raise GearsymError(f"--vary: {' x '.join(str(len(a)) for a in axes.values())} = "
                           f"{count} designs; at most {MAX_DESIGNS} per sweep.")
    designs = sweep_designs(axes)
    speeds = range_values(speed_kmh, "--speed", SPEED_KMH)
    axis = "accel_mps2" if accel is not None else "dtd_percent"
    values = (range_values(accel, "--accel", ACCEL_MPS2) if accel is not None
              else range_values(dtd, "--dtd", DTD_PERCENT))
    _grid_size(speeds, values)
    _setup_checks(transfer_time)
    _profile_check(transfer_profile)
    max_sync_time = _max_sync(max_sync_time)
    for extreme in (designs[0], designs[-1]):  # bad input fails here, before any cluster
        p = {**(params or {}), **extreme}
        _setup(arch, _shifts(module, shift, p)[0], float(speeds[0]), 0.0, None, transfer_time,
               vehicle, p)
    task = lambda d: (arch, shift, speeds, values, axis, transfer_time, vehicle,  # noqa: E731
                      params, d, max_sync_time, transfer_profile)
    if scheduler is None and workers in (None, 1) and not _have_dask():
        results = _run_here(designs, progress, task)
    else:
        results = _run_dask(designs, scheduler, workers, progress, task)
    ranked = sorted(results, key=lambda r: -r["coverage"])
    from .numeric.setup import used_parameters
    from .numeric.vehicle import Vehicle, load_vehicle

    topo, veh_set = split_overrides(params or {}, module.PARAMETERS)
    veh = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
    out = {"architecture": architecture_name(arch, module.NAME), "shift": shift,
           "speed_kmh": speeds, axis: values, "varied": list(vary), "designs": ranked,
           "parameters": used_parameters(topo, veh.with_overrides(veh_set) if veh_set else veh,
                                         params or {}),
           "transfer_time_s": transfer_time,
           "max_sync_time_s": max_sync_time}
    return jsonable(out)


def _have_dask() -> bool:
    """Whether Dask distributed (the ``sweep`` extra) can be imported."""
    import importlib.util

    return importlib.util.find_spec("distributed") is not None


def _checked(result: dict) -> dict:
    """A design's result, or its failure (:func:`_design`) as one paragraph naming it."""
    if "error" in result:
        shown = ", ".join(f"{k}={v:g}" for k, v in result["params"].items())
        raise GearsymError(f"design {shown}: {result['error']}")
    return result


def _run_here(designs, progress, args: Callable) -> list[dict]:
    """Every design in this process, one after the other (no Dask)."""
    bar = Progress("sweep", progress)
    results = []
    try:
        for d in designs:
            results.append(_checked(_design(*args(d))))
            bar(len(results), len(designs))
    except BaseException:  # its message starts on a line of its own
        bar.end()
        raise
    return results


def _run_dask(designs, scheduler, workers, progress, args: Callable) -> list[dict]:
    try:
        from distributed import TimeoutError as DaskTimeout
        from distributed import wait
    except ImportError:  # pragma: no cover - the sweep extra is missing
        raise GearsymError("gearsym sweep needs Dask distributed: pip install "
                           "'gearsym[sweep]'.") from None
    from .dask_client import DeferredInterrupt, connect, probe_scheduler, quiet_logs

    cluster = None
    if scheduler is not None:
        probe_scheduler(scheduler)
    with DeferredInterrupt() as interrupt:
        client, cluster = connect(scheduler, workers, os.cpu_count() or 1)
        quiet = False
        try:
            futures = [client.submit(_design, *args(d), pure=False) for d in designs]
            bar = Progress("sweep", progress)
            done, pending = 0, set(futures)
            try:
                while pending:
                    interrupt.check()  # Ctrl-C, here rather than inside Dask's own calls
                    try:
                        finished, pending = wait(pending, timeout=0.25,
                                                 return_when="FIRST_COMPLETED")
                    except (TimeoutError, DaskTimeout):
                        continue
                    for future in finished:
                        done += 1
                        bar(done, len(futures))
                        _checked(future.result())
            except BaseException as exc:  # its message starts on a line of its own
                bar.end()
                if isinstance(exc, KeyboardInterrupt):  # what Dask logs as it stops the
                    quiet = True                        # running tasks is not news
                raise
            return client.gather(futures)
        finally:
            with quiet_logs("distributed", "tornado", enabled=quiet):
                client.close()
                if cluster is not None:
                    cluster.close()
