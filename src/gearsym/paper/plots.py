"""Figures (matplotlib, Agg): trajectories and limit maps. Units converted here, at the edge:
rpm, kW, km/h. Output is deterministic (no dates, fixed SVG hash salt)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..numeric.trajectory import Trajectory  # noqa: E402
from ..units import RPM  # noqa: E402

plt.rcParams.update({"svg.hashsalt": "gearsym", "figure.dpi": 100, "font.size": 9})


def save(fig, out: Path, stem: str) -> list[Path]:
    """Write ``stem``.png and ``stem``.svg; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png", out / f"{stem}.svg"]
    from .. import outputs

    try:
        outputs.save_figure(fig, paths[0], dpi=110, metadata={"Software": None})
        outputs.save_figure(fig, paths[1], metadata={"Date": None, "Creator": None})
    finally:
        plt.close(fig)
    return paths


def _shade(ax, tr: Trajectory) -> None:
    sat = tr.saturated
    if not sat.any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, sat.astype(int), 0]))
    for i0, i1 in zip(edges[::2], edges[1::2]):
        ax.axvspan(tr.t[i0], tr.t[min(i1, len(tr.t) - 1)], color="tab:red", alpha=0.15, lw=0)


def _legend_outside(ax) -> None:
    """The legend right of the axes, so it never covers a trace."""
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def trajectory_figure(tr: Trajectory, other: Trajectory | None = None,
                      labels: tuple[str, str] = ("", ""), title: str | None = None):
    """Motor torque, element torques, speeds and power against time (the paper's T01-T07).
    ``other`` is drawn dotted (T05: the I_r = I_s = 0 model). Element torques carry the
    paper's names: T_n is the element that gear n engages (T_A of shift 2:1 is T_2).
    ``title`` defaults to the figure's name, architecture and shift."""
    gear_a, _, gear_b = tr.shift.partition(":")
    name_a, name_b = f"$T_{{{gear_a}}}$ (off-going)", f"$T_{{{gear_b}}}$ (on-coming)"
    fig, axes = plt.subplots(3, 1, figsize=(7.8, 6.6), sharex=True, constrained_layout=True)
    for traj, style, suffix in ((tr, "-", labels[0]), (other, ":", labels[1])):
        if traj is None:
            continue
        ax = axes[0]
        ax.plot(traj.t, traj.T_m, style, color="tab:blue", label=f"$T_m${suffix}")
        ax.plot(traj.t, traj.T_A, style, color="tab:orange", label=f"{name_a}{suffix}")
        ax.plot(traj.t, traj.T_B, style, color="tab:green", label=f"{name_b}{suffix}")
        axes[1].plot(traj.t, traj.w_in / RPM, style, color="tab:blue", label=f"motor{suffix}")
        axes[2].plot(traj.t, traj.P_m / 1e3, style, color="tab:blue", label=f"$P_m${suffix}")
    axes[0].plot(tr.t, tr.T_avail, "--", color="0.4", lw=0.8, label="$\\pm T_{avail}$")
    axes[0].plot(tr.t, -tr.T_avail, "--", color="0.4", lw=0.8)
    axes[1].plot(tr.t, tr.r_A * tr.w_out / RPM, "--", color="0.5", lw=0.8,
                 label=f"gear {gear_a} speed")
    axes[1].plot(tr.t, tr.r_B * tr.w_out / RPM, "-.", color="0.5", lw=0.8,
                 label=f"gear {gear_b} speed")
    axes[2].plot(tr.t, tr.T_avail * np.abs(tr.w_in) / 1e3, "--", color="0.4", lw=0.8,
                 label="motor limit")
    for ax, ylabel in zip(axes, ("torque [N m]", "speed [rpm]", "motor power [kW]")):
        _shade(ax, tr)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        _legend_outside(ax)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(title or f"{tr.name}: {tr.arch}, shift {tr.shift}", fontsize=9)
    return fig


def lim1_figure(d: dict):
    fig, ax = plt.subplots(figsize=(5.6, 3.8), layout="constrained")
    ax.plot(d["t"], d["delta_m"], color="tab:blue", label="$\\Delta_M$ at the motor limit")
    ax.axhline(d["delta_m_max"], ls="--", color="tab:red",
               label=f"largest reachable ({d['stop']}): {d['delta_m_max']:.1f} rad/s")
    ax.set_xlabel("time in the speed phase [s]")
    ax.set_ylabel("$\\Delta_M$ [rad/s]")
    ax.set_title(f"LIM1: {d['arch']}, {d['speed_kmh']:g} km/h, {d['accel']:g} m/s^2",
                 fontsize=9)
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncol=2, fontsize=7)  # below, off the curve
    return fig


def lim2_figure(d: dict):
    """LIM2: Delta_S against the starting Delta_M per t_tr; Delta_S < 0 (the off-going torque
    reverses: jerk) shaded, the largest reachable Delta_M marked, beyond it unreachable."""
    fig, ax = plt.subplots(figsize=(6.6, 3.6), constrained_layout=True)
    dm_max = d["delta_m_max"]
    for t_tr, ds in d["delta_s"].items():
        ax.plot(d["delta_m"], ds, label=f"$t_{{tr}}$ = {t_tr:g} s")
    ax.axhline(0, color="k", lw=0.8)
    x_hi = 1.15 * dm_max if dm_max > 0 else 1.0
    ax.set_xlim(0, x_hi)
    lo = min(float(np.nanmin(ds)) for ds in d["delta_s"].values())
    hi = max(float(np.nanmax(ds)) for ds in d["delta_s"].values())
    pad = 0.08 * (hi - lo or 1.0)
    ax.set_ylim(min(lo, 0) - pad, max(hi, 0) + pad)
    ax.axhspan(min(lo, 0) - pad, 0, color="tab:red", alpha=0.10, lw=0, gid="delta-s-negative",
               label="$\\Delta_S < 0$: off-going torque reverses")
    ax.axvline(dm_max, color="tab:red", ls="--", lw=1, gid="delta-m-max",
               label=f"largest reachable $\\Delta_M$ = {dm_max:.1f} rad/s")
    ax.axvspan(dm_max, x_hi, color="0.5", alpha=0.12, lw=0, hatch="//",
               label="$\\Delta_M$ not reachable")
    ax.set_xlabel("$\\Delta_M$ at the start of the torque transfer [rad/s]")
    ax.set_ylabel("$\\Delta_S$ at its end [rad/s]")
    ax.set_title(f"LIM2: {d['arch']}, {d['speed_kmh']:g} km/h, {d['accel']:g} m/s^2",
                 fontsize=9)
    ax.grid(alpha=0.3)
    _legend_outside(ax)
    return fig


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return list(zip(edges[::2], edges[1::2] - 1))


#: Hatches of LIMdownshift's never-synchronising ranges, one per architecture: where two
#: overlap the hatches cross, and no blend of two fills makes a colour the legend lacks.
NEVER_HATCHES = ("////", "\\\\\\\\", "||||", "----")


def lim_downshift_figure(d: dict):
    """LIMdownshift over the whole acceleration range computed; where an architecture never
    synchronises, the range is hatched in its colour (no fill)."""
    fig, ax = plt.subplots(figsize=(6.6, 3.6), constrained_layout=True)
    a = np.asarray(d["accel"])
    half = 0.5 * (a[1] - a[0]) if len(a) > 1 else 0.05
    for k, (arch, ts) in enumerate(d["t_s"].items()):
        color = f"C{k}"
        ax.plot(a, ts, marker=".", ms=3, color=color, label=f"{arch}: $t_s$", gid=f"t_s-{arch}")
        never = ~np.isfinite(np.asarray(ts, dtype=float))
        for n, (i0, i1) in enumerate(_runs(never)):
            ax.axvspan(a[i0] - half, a[i1] + half, facecolor="none", edgecolor=color,
                       hatch=NEVER_HATCHES[k % len(NEVER_HATCHES)], lw=0, alpha=0.6,
                       gid=f"never-{arch}",
                       label=f"{arch}: never synchronises" if n == 0 else None)
    ax.set_xlim(a[0] - half, a[-1] + half)
    ax.set_xlabel("vehicle acceleration $a_r$ [m/s^2]")
    ax.set_ylabel("synchronisation time $t_s$ [s]")
    ax.set_title(f"LIMdownshift: power-on downshift at {d['speed_kmh']:g} km/h", fontsize=9)
    ax.grid(alpha=0.3)
    _legend_outside(ax)
    return fig


def simulation_figure(runs: dict):
    """Vehicle acceleration of each forward-simulated shift against the no-jerk target."""
    fig, axes = plt.subplots(len(runs), 1, figsize=(6.4, 1.6 * len(runs) + 0.6), sharex=False,
                             constrained_layout=True, squeeze=False)
    for ax, (name, (res, m, a_target)) in zip(axes[:, 0], runs.items()):
        ax.plot(res.t, res.accel, color="tab:blue", lw=1, label="simulated")
        ax.axhline(a_target, ls="--", color="0.4", lw=0.8, label="no-jerk target")
        if np.any(res.clipped):
            ax.fill_between(res.t, ax.get_ylim()[0], ax.get_ylim()[1], where=res.clipped,
                            color="tab:red", alpha=0.15, lw=0, label="motor clipped")
        ax.set_ylabel("a [m/s^2]")
        ax.set_title(f"{name}: peak jerk {m['peak_jerk']:.1f} m/s^3 "
                     f"({m['peak_jerk_filtered']:.1f} after a {m['jerk_cutoff_hz']:g} Hz "
                     f"low-pass), VDV {m['vdv']:.3f} (W_d-weighted {m['vdv_wd']:.3f}) "
                     f"m/s^1.75,\ntorque hole {m['hole_duration']:.3f} s", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axes[-1, 0].set_xlabel("time [s]")
    return fig
