"""Figures of ``gearsym map`` and ``gearsym sweep`` (matplotlib, imported only here)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .scenarios import TABLE3

#: Preferred colour of a deciding limit (feasible cells green). A binding that
#: :data:`gearsym.numeric.envelope.BINDINGS` gains later gets one of :data:`SPARE` (see
#: :func:`colours`), so that every binding has a colour and a legend entry.
PREFERRED = {
    "none": "#7fc97f",
    "motor power": "#f4a582",
    "motor torque": "#d6604d",
    "motor speed": "#92c5de",
    "delta_s < 0 after the transfer": "#fdd49e",
    "never synchronises": "#8073ac",
    "off-going element would have to drive": "#a6761d",
    "one-way element would carry negative torque": "#c2a5cf",
    "demand over 100 %": "#878787",
    "sync time": "#fee08b",
    "premise": "#4d4d4d",
    "gear B cannot carry the demand": "#35978f",
    "torque-rate limit": "#8c510a",
}
#: Distinct colours for bindings that :data:`PREFERRED` does not know (in order).
SPARE = ("#e7298a", "#66a61e", "#e6ab02", "#1b9e77", "#7570b3", "#d95f02", "#a6cee3",
         "#b15928", "#fb9a99", "#cab2d6", "#ffff99", "#01665e")
#: How the legend names a binding (others: the binding itself).
LABELS = {"none": "feasible", "delta_s < 0 after the transfer": "ΔS < 0 after the transfer"}
NO_VERDICT = "no verdict: "


def colours(bindings=None) -> dict[str, str]:
    """A colour for every binding of ``bindings`` (default: every entry of
    :data:`gearsym.numeric.envelope.BINDINGS`): :data:`PREFERRED`'s, else the next unused
    colour of :data:`SPARE` (then of matplotlib's tab20), never one already taken."""
    from matplotlib import colormaps
    from matplotlib.colors import to_hex

    from ..numeric.envelope import BINDINGS

    names = list(BINDINGS if bindings is None else bindings)
    out = {k: PREFERRED[k] for k in names if k in PREFERRED}
    spare = [c for c in (*SPARE, *(to_hex(c) for c in colormaps["tab20"].colors))
             if c not in out.values()]
    for k in names:
        if k not in out:
            out[k] = spare.pop(0)
    return out


def cell_edges(v: np.ndarray) -> np.ndarray:
    """Cell edges around the grid values (the values at the cells' centres)."""
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _colour(key: str, table: dict[str, str]) -> str:
    """A region's colour; no-verdict regions are the limit's colour paled towards grey."""
    if not key.startswith(NO_VERDICT):
        return table[key]
    from matplotlib.colors import to_hex, to_rgb

    rgb = np.array(to_rgb(table[key.removeprefix(NO_VERDICT)]))
    return to_hex(0.45 * rgb + 0.55 * np.array([0.85, 0.85, 0.85]))


def _label(key: str) -> str:
    """The legend entry of a region."""
    if key.startswith(NO_VERDICT):
        limit = key.removeprefix(NO_VERDICT)
        return "no verdict" + ("" if limit == "premise" else f" ({LABELS.get(limit, limit)})")
    return LABELS.get(key, key)


#: The paper's own architectures and shifts: its Table 3 scenarios are marked only on these.
PAPER_ARCHITECTURES = ("dct", "dct-owc", "dbt", "dbt-owc")
PAPER_SHIFTS = ("1:2", "2:1")


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def map_figure(m, title: str | None = None):
    """Verdict regions of a map shaded by the deciding limit, every region's colour in a
    legend beside the axes (no-verdict cells hatched, paler); the feasibility boundary; the
    paper's Table 3 scenarios on the paper's architectures and shifts with its vehicle."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    plt = pyplot()
    f = m.fields
    feas = f["feasible"]
    from ..numeric.envelope import BINDINGS

    present = np.unique(m["binding"]).tolist()
    table = colours([*BINDINGS, *(k for k in present if k not in BINDINGS)])
    # Region key: the binding, split by verdict where a binding has both (e.g. no verdict).
    binding = m["binding"]
    keys = np.where(np.isnan(feas), np.char.add(NO_VERDICT, np.where(
        binding == "none", "premise", binding)), binding).astype(str)
    names = [k for k in table if (keys == k).any()]
    names += [NO_VERDICT + k for k in table if (keys == NO_VERDICT + k).any()]
    code = np.zeros(keys.shape, int)
    for i, k in enumerate(names):
        code[keys == k] = i
    fig, ax = plt.subplots(figsize=(10.0, 5.4), dpi=110)
    x, y = m.speed_kmh, m.values
    ex, ey = cell_edges(x), cell_edges(y)

    cmap = ListedColormap([_colour(k, table) for k in names])
    ax.pcolormesh(ex, ey, code.T, cmap=cmap, vmin=-0.5, vmax=len(names) - 0.5,
                  shading="flat", gid="regions")
    unknown = np.isnan(feas)
    if unknown.any():  # hatch the no-verdict cells: they read apart from the limit's colour
        ax.pcolor(ex, ey, np.ma.masked_where(~unknown, unknown.astype(float)).T,
                  facecolor="none", edgecolor="0.25", hatch="///", lw=0.0, gid="no-verdict")
    handles = [Patch(facecolor=_colour(k, table), edgecolor="0.25", lw=0.5, label=_label(k),
                     hatch="///" if k.startswith(NO_VERDICT) else None, gid=f"region-{k}")
               for k in names]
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
                (line,) = ax.plot(x, yv, style, color="black", lw=1.6,
                                  label=f"feasibility boundary ({which} feasible)")
                handles.append(line)
    if _paper_scenarios_apply(m):
        direction = "up" if m.upshift else "down"
        for row in TABLE3:
            if row.direction != direction:
                continue
            yv = row.accel if m.axis == "accel_mps2" else row.dtd_percent
            if yv is None or not (y[0] <= yv <= y[-1] and x[0] <= row.speed_kmh <= x[-1]):
                continue
            ax.plot(row.speed_kmh, yv, marker="*", ms=14, color="black", mec="white",
                    ls="none", gid=f"paper-scenario-{row.number}")
            ax.annotate(f"paper scenario {row.number}", (row.speed_kmh, yv),
                        textcoords="offset points", xytext=(8, 6), fontsize=8,
                        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none",
                              "alpha": 0.8})
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8,
              title="deciding limit", title_fontsize=8, frameon=False, borderaxespad=0.0)
    ax.set_xlabel("vehicle speed at the start of the shift (km/h)")
    ax.set_ylabel("vehicle acceleration (m/s²)" if m.axis == "accel_mps2"
                  else "driver torque demand (% of the motor torque available)")
    ax.set_title(title or f"{m.architecture}, shift {m.shift}: no-jerk feasibility "
                          f"({100 * m.coverage:.0f} % of the grid feasible)", fontsize=10)
    ax.set_xlim(ex[0], ex[-1])
    ax.set_ylim(ey[0], ey[-1])
    fig.tight_layout()
    return fig


def _paper_scenarios_apply(m) -> bool:
    """The paper's Table 3 scenarios belong on a map of one of its architectures, for its
    shift between gears 1 and 2, with its example vehicle."""
    return bool(m.paper_vehicle) and m.architecture in PAPER_ARCHITECTURES \
        and m.shift in PAPER_SHIFTS


def sweep_figure(result: dict):
    """Coverage of each design against each varied parameter (one panel per parameter; with
    two parameters, a coverage map)."""
    plt = pyplot()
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
        im = ax.pcolormesh(cell_edges(np.array(xs)), cell_edges(np.array(ys)), 100 * grid,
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
    plt = pyplot()
    paths = [folder / f"{name}.png", folder / f"{name}.svg"]
    from .. import outputs

    try:
        for p in paths:
            outputs.save_figure(fig, p)
    finally:
        plt.close(fig)
    return paths
