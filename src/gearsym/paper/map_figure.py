"""Figures of ``gearsym map`` and ``gearsym sweep`` (matplotlib, imported only here)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .scenarios import TABLE3

#: Colour of each deciding limit (feasible cells green; no verdict grey).
COLOURS = {
    "none": "#9ad39a",
    "motor power": "#f4a582",
    "motor torque": "#d6604d",
    "motor speed": "#92c5de",
    "delta_s < 0 after the transfer": "#fddbc7",
    "never synchronises": "#b2abd2",
    "off-going element would have to drive": "#e0e0e0",
    "one-way element would carry negative torque": "#c2a5cf",
    "demand over 100 %": "#f7f7f7",
    "sync time": "#fee08b",
    "premise": "#bababa",
}
LABELS = {"none": "feasible", "delta_s < 0 after the transfer": "ΔS < 0 after transfer"}


def _edges(v: np.ndarray) -> np.ndarray:
    """Cell edges around the grid values (the values at the cells' centres)."""
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _colour(key: str) -> str:
    """A region's colour; no-verdict regions are the limit's colour paled towards grey."""
    if not key.startswith("no verdict: "):
        return COLOURS[key]
    from matplotlib.colors import to_hex, to_rgb

    rgb = np.array(to_rgb(COLOURS[key.removeprefix("no verdict: ")]))
    return to_hex(0.45 * rgb + 0.55 * np.array([0.85, 0.85, 0.85]))


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def map_figure(m, title: str | None = None):
    """Verdict regions of a map shaded by the deciding limit, each labelled in place; the
    feasibility boundary; the paper's Table 3 scenarios when the vehicle is the paper's."""
    from matplotlib.colors import ListedColormap
    from scipy import ndimage

    plt = _pyplot()
    f = m.fields
    feas = f["feasible"]
    # Region key: the binding, split by verdict where a binding has both (e.g. no verdict).
    binding = m["binding"]
    keys = np.where(np.isnan(feas), np.char.add("no verdict: ", np.where(
        binding == "none", "premise", binding)), binding).astype(str)
    names = [k for k in COLOURS if (keys == k).any()]
    names += [f"no verdict: {k}" for k in COLOURS if (keys == f"no verdict: {k}").any()]
    code = np.zeros(keys.shape, int)
    for i, k in enumerate(names):
        code[keys == k] = i
    fig, ax = plt.subplots(figsize=(8.0, 5.4), dpi=110)
    x, y = m.speed_kmh, m.values

    cmap = ListedColormap([_colour(k) for k in names])
    ax.pcolormesh(_edges(x), _edges(y), code.T, cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5,
                  shading="flat")
    for i, k in enumerate(names):  # a label in the largest patch of each region
        lab, n = ndimage.label(code == i)
        if not n:
            continue
        sizes = ndimage.sum(np.ones_like(lab), lab, index=range(1, n + 1))
        big = int(np.argmax(sizes)) + 1
        if sizes[big - 1] < max(2, 0.004 * code.size):
            continue
        ii, jj = np.nonzero(lab == big)
        c = np.argmin((ii - ii.mean()) ** 2 + (jj - jj.mean()) ** 2)
        label = k.replace("no verdict: ", "no verdict (") + ")" if k.startswith("no ") else k
        ax.text(x[ii[c]], y[jj[c]], LABELS.get(label, label), ha="center", va="center",
                fontsize=8,
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.75})
    b = m.boundary
    if b is not None:
        key = "accel" if m.axis == "accel_mps2" else "dtd"
        unit = "mps2" if key == "accel" else "percent"
        for side, style in (("max", "-"), ("min", "--")):
            yv = np.asarray(b[f"{key}_{side}_{unit}"], float)
            edge = np.asarray(b[f"{side}_at_range_end"], bool)
            yv = np.where(edge, np.nan, yv)
            if np.isfinite(yv).any():
                which = "largest" if side == "max" else "smallest"
                ax.plot(x, yv, style, color="black", lw=1.6,
                        label=f"feasibility boundary ({which} feasible)")
        ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    if m.paper_vehicle:
        direction = "up" if m.upshift else "down"
        for row in TABLE3:
            if row.direction != direction:
                continue
            yv = row.accel if m.axis == "accel_mps2" else row.dtd_percent
            if yv is None or not (y[0] <= yv <= y[-1] and x[0] <= row.speed_kmh <= x[-1]):
                continue
            ax.plot(row.speed_kmh, yv, marker="*", ms=14, color="black", mec="white")
            ax.annotate(f"paper scenario {row.number}", (row.speed_kmh, yv),
                        textcoords="offset points", xytext=(8, 6), fontsize=8)
    ax.set_xlabel("vehicle speed at the start of the shift (km/h)")
    ax.set_ylabel("vehicle acceleration (m/s²)" if m.axis == "accel_mps2"
                  else "driver torque demand (% of the motor torque available)")
    ax.set_title(title or f"{m.architecture}, shift {m.shift}: no-jerk feasibility "
                          f"({100 * m.coverage:.0f} % of the grid feasible)")
    ax.set_xlim(_edges(x)[0], _edges(x)[-1])
    ax.set_ylim(_edges(y)[0], _edges(y)[-1])
    fig.tight_layout()
    return fig


def sweep_figure(result: dict):
    """Coverage of each design against each varied parameter (one panel per parameter; with
    two parameters, a coverage map)."""
    plt = _pyplot()
    names = result["varied"]
    designs = result["designs"]
    cov = np.array([d["coverage"] for d in designs])
    if len(names) == 2:
        xs = sorted({d["params"][names[0]] for d in designs})
        ys = sorted({d["params"][names[1]] for d in designs})
        grid = np.full((len(ys), len(xs)), np.nan)
        for d, c in zip(designs, cov):
            grid[ys.index(d["params"][names[1]]), xs.index(d["params"][names[0]])] = c
        fig, ax = plt.subplots(figsize=(6.5, 5.0), dpi=110)
        im = ax.pcolormesh(_edges(np.array(xs)), _edges(np.array(ys)), 100 * grid,
                           cmap="viridis", shading="flat")
        if grid.size <= 400:
            for (r, c), val in np.ndenumerate(grid):
                ax.text(xs[c], ys[r], f"{100 * val:.0f}", ha="center", va="center",
                        fontsize=7, color="white" if val < np.nanmean(grid) else "black")
        fig.colorbar(im, ax=ax, label="coverage (% of envelope points feasible)")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
    else:
        fig, axes = plt.subplots(1, len(names), figsize=(4.5 * len(names), 4.0), dpi=110,
                                 squeeze=False)
        for ax, name in zip(axes[0], names):
            xv = np.array([d["params"][name] for d in designs])
            ax.plot(xv, 100 * cov, "o", ms=4)
            ax.set_xlabel(name)
            ax.set_ylabel("coverage (% of envelope points feasible)")
            ax.grid(alpha=0.3)
    fig.suptitle(f"{result['architecture']}, shift {result['shift']}: coverage by design")
    fig.tight_layout()
    return fig


def save(fig, folder: Path, name: str) -> list[Path]:
    """Write NAME.png and NAME.svg and close the figure."""
    plt = _pyplot()
    paths = [folder / f"{name}.png", folder / f"{name}.svg"]
    from .. import outputs

    try:
        for p in paths:
            outputs.save_figure(fig, p)
    finally:
        plt.close(fig)
    return paths
