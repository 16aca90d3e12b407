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
    fig.savefig(paths[0], dpi=110, metadata={"Software": None})
    fig.savefig(paths[1], metadata={"Date": None, "Creator": None})
    plt.close(fig)
    return paths


def _shade(ax, tr: Trajectory) -> None:
    sat = tr.saturated
    if not sat.any():
        return
    edges = np.flatnonzero(np.diff(np.r_[0, sat.astype(int), 0]))
    for i0, i1 in zip(edges[::2], edges[1::2]):
        ax.axvspan(tr.t[i0], tr.t[min(i1, len(tr.t) - 1)], color="tab:red", alpha=0.15, lw=0)


def trajectory_figure(tr: Trajectory, other: Trajectory | None = None,
                      labels: tuple[str, str] = ("", "")):
    """Motor torque, element torques, speeds and power against time (the paper's T01-T07).
    ``other`` is drawn dotted (T05: the I_r = I_s = 0 model)."""
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 6.6), sharex=True, constrained_layout=True)
    for traj, style, suffix in ((tr, "-", labels[0]), (other, ":", labels[1])):
        if traj is None:
            continue
        ax = axes[0]
        ax.plot(traj.t, traj.T_m, style, color="tab:blue", label=f"T_m{suffix}")
        ax.plot(traj.t, traj.T_A, style, color="tab:orange", label=f"T_A{suffix}")
        ax.plot(traj.t, traj.T_B, style, color="tab:green", label=f"T_B{suffix}")
        axes[1].plot(traj.t, traj.w_in / RPM, style, color="tab:blue", label=f"motor{suffix}")
        axes[2].plot(traj.t, traj.P_m / 1e3, style, color="tab:blue", label=f"P_m{suffix}")
    axes[0].plot(tr.t, tr.T_avail, "--", color="0.4", lw=0.8, label="T_avail")
    axes[0].plot(tr.t, -tr.T_avail, "--", color="0.4", lw=0.8)
    axes[1].plot(tr.t, tr.r_A * tr.w_out / RPM, "--", color="0.5", lw=0.8, label="gear A speed")
    axes[1].plot(tr.t, tr.r_B * tr.w_out / RPM, "-.", color="0.5", lw=0.8, label="gear B speed")
    axes[2].plot(tr.t, tr.T_avail * np.abs(tr.w_in) / 1e3, "--", color="0.4", lw=0.8,
                 label="motor limit")
    for ax, ylabel in zip(axes, ("torque [N m]", "speed [rpm]", "motor power [kW]")):
        _shade(ax, tr)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="best")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"{tr.name}: {tr.arch}, shift {tr.shift}", fontsize=9)
    return fig


def lim1_figure(d: dict):
    fig, ax = plt.subplots(figsize=(5.2, 3.4), constrained_layout=True)
    ax.plot(d["t"], d["delta_m"], color="tab:blue", label="Delta_M at the motor limit")
    ax.axhline(d["delta_m_max"], ls="--", color="tab:red",
               label=f"largest reachable ({d['stop']}): {d['delta_m_max']:.1f} rad/s")
    ax.set_xlabel("time in the speed phase [s]")
    ax.set_ylabel("Delta_M [rad/s]")
    ax.set_title(f"LIM1: {d['arch']}, {d['speed_kmh']:g} km/h, {d['accel']:g} m/s^2",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def lim2_figure(d: dict):
    fig, ax = plt.subplots(figsize=(5.2, 3.4), constrained_layout=True)
    for t_tr, ds in d["delta_s"].items():
        ax.plot(d["delta_m"], ds, label=f"t_tr = {t_tr:g} s")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("Delta_M at the start of the torque transfer [rad/s]")
    ax.set_ylabel("Delta_S at its end [rad/s]")
    ax.set_title(f"LIM2: {d['arch']}, {d['speed_kmh']:g} km/h, {d['accel']:g} m/s^2",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def lim_downshift_figure(d: dict):
    fig, ax = plt.subplots(figsize=(5.2, 3.4), constrained_layout=True)
    for arch, ts in d["t_s"].items():
        ax.plot(d["accel"], ts, marker=".", ms=3, label=arch)
    ax.set_xlabel("vehicle acceleration a_r [m/s^2]")
    ax.set_ylabel("synchronisation time t_s [s]")
    ax.set_title(f"LIMdownshift: power-on downshift at {d['speed_kmh']:g} km/h "
                 "(gaps: never synchronises)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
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
        ax.set_title(f"{name}: peak jerk {m['peak_jerk']:.1f} m/s^3, VDV {m['vdv']:.3f} "
                     f"m/s^1.75, torque hole {m['hole_duration']:.3f} s", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="lower right")
    axes[-1, 0].set_xlabel("time [s]")
    return fig
