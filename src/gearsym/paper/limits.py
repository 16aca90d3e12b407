"""The paper's limit figures and summary table, computed: LIM1, LIM2, LIMdownshift, Table 4.

Runs on the solver (Theorems 2 and 3) for the paper's example vehicle.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..generated import vehicle as vehicle_load
from ..numeric.check import check
from ..numeric.setup import setup
from ..numeric.theorem2 import delta_s, speed_phase, theorem2_model
from ..numeric.theorem3 import theorem3_batch
from ..numeric.types import DEFAULT_TRANSFER_TIME
from ..units import KMH
from .scenarios import TABLE3, paper_setup

TABLE4_COLUMNS = ("dct-owc", "dct", "dbt-owc", "dbt")  # the paper's one-way / friction pairs


def lim1(arch: str = "dct", speed_kmh: float = 65.0, accel: float = 1.0,
         horizon: float = 3.0) -> dict:
    """LIM1: Delta_M(t) in the speed phase at the motor limit; not every Delta_M is reachable.

    Returns time (s), Delta_M (rad/s), the largest reachable Delta_M and what stops it.
    """
    s = setup(arch, "up", speed_kmh, accel=accel)
    m = theorem2_model(s.shift, s.scenario, s.motor, s.vehicle.dTdt_max)
    t_end, w_end, stop = speed_phase(m, None, t_max=horizon)
    w0 = s.shift.consts["r_A"] * s.scenario.w_out0
    sol = solve_ivp(lambda t, y: [m.dw_speed(t, y[0])], (0, t_end), [w0], dense_output=True,
                    rtol=1e-9, atol=1e-9, max_step=0.01)
    t = np.linspace(0, t_end, 300)
    return {"arch": arch, "speed_kmh": speed_kmh, "accel": accel, "t": t,
            "delta_m": m.delta(t, sol.sol(t)[0]), "delta_m_max": float(m.delta(t_end, w_end)),
            "stop": stop, "w_max": s.motor.w_max}


def lim2(arch: str = "dct", speed_kmh: float = 65.0, accel: float = 1.0,
         transfer_times=(0.1, 0.2, 0.3, 0.4), n: int = 25) -> dict:
    """LIM2: Delta_S after the torque transfer against the starting Delta_M, for several t_tr."""
    s = setup(arch, "up", speed_kmh, accel=accel)
    m = theorem2_model(s.shift, s.scenario, s.motor, s.vehicle.dTdt_max)
    t_end, w_end, _ = speed_phase(m, None)
    dm_max = float(m.delta(t_end, w_end))
    dm = np.linspace(0, dm_max, n)
    curves = {t_tr: np.array([delta_s(m, x, t_tr)[0] for x in dm])
              for t_tr in transfer_times}
    return {"arch": arch, "speed_kmh": speed_kmh, "accel": accel, "delta_m": dm,
            "delta_s": curves, "delta_m_max": dm_max}


def lim_downshift(archs=("dct", "dbt"), speed_kmh: float = 18.0, accels=None) -> dict:
    """LIMdownshift: synchronisation time t_s against the acceleration at 18 km/h (Theorem 3,
    vectorised over the accelerations; nan where ``check`` does not say feasible)."""
    accels = np.linspace(0.1, 3.0, 59) if accels is None else np.asarray(accels)
    out = {"speed_kmh": speed_kmh, "accel": accels, "t_s": {}}
    for arch in archs:
        s = setup(arch, "down", speed_kmh, accel=0.0)
        sh, veh = s.shift, s.vehicle
        F = sh.consts["F"]
        a = np.asarray(accels)
        T_o = vehicle_load.output_torque(veh.m, veh.r_w, veh.A_f, veh.C_d, veh.C_r, veh.rho, veh.g,
                                 veh.alpha, speed_kmh * KMH, a)["T_o"]
        b = theorem3_batch(sh, s.motor, s.scenario.w_out0, F * a / veh.r_w, T_o)
        out["t_s"][arch] = np.where(b["feasible"], b["t_s"], np.nan)
    return out


def lim_downshift_caption(d: dict) -> str:
    """LIMdownshift's caption, read off its data: how each architecture's t_s moves with the
    acceleration, and from where the motor never synchronises (Theorem 3, Eq:thm3)."""
    a = np.asarray(d["accel"], dtype=float)
    parts = []
    for arch, ts in d["t_s"].items():
        ts = np.asarray(ts, dtype=float)
        ok = np.isfinite(ts)
        if not ok.any():
            parts.append(f"{arch}: the motor never synchronises on this range")
            continue
        last = int(np.flatnonzero(ok)[-1])
        run = ts[: last + 1]
        steps = np.diff(run[np.isfinite(run)])
        low = int(np.nanargmin(run))
        if (steps > 0).all():
            trend = "t_s grows with a_r"
        elif (steps < 0).all():
            trend = "t_s falls as a_r grows"
        elif (steps[:low] < 0).all() and (steps[low:] > 0).all():
            trend = (f"t_s falls as a_r grows up to {a[low]:.3g} m/s^2 (shortest, "
                     f"{run[low]:.2f} s), then grows")
        else:
            trend = "t_s rises and falls with a_r"
        tail = (f"; from {a[last + 1]:.3g} m/s^2 on the motor never synchronises"
                if last + 1 < len(a) and not ok[last + 1:].any() else "")
        parts.append(f"{arch}: {trend}{tail}")
    return (f"Power-on downshift at {d['speed_kmh']:g} km/h with the acceleration varied, "
            "synchronisation time t_s (hatched: the motor never synchronises). "
            + "; ".join(parts) + ".")


def table4(t_tr: float = DEFAULT_TRANSFER_TIME) -> list[dict]:
    """Table 4 (tbl:SummaryCap), computed: every scenario of Table 3 on every built-in, with
    the paper's settings (Theorem 2's linear transfer over t_tr)."""
    rows = []
    for sc in TABLE3:
        for arch in TABLE4_COLUMNS:
            s = paper_setup(sc.number, arch)
            v = check(s.shift, s.scenario, s.motor, t_tr, s.vehicle.dTdt_max,
                      transfer_profile="linear")
            rows.append({"scenario": sc.number, "architecture": arch, "shift": v.shift,
                         "theorem": v.theorem, "feasible": v.feasible, "reason": v.reason,
                         "dtd_percent": v.values["scenario"]["dtd_percent"]})
    return rows
