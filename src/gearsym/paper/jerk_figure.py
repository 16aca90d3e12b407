"""The figure of ``gearsym map --least-jerk`` (matplotlib, imported only here): the envelope
shaded by the least peak vehicle jerk, with contours at the user's levels."""

from __future__ import annotations

import numpy as np

from .map_figure import cell_edges, pyplot


def least_jerk_figure(m, levels: tuple[float, ...] = (2.0, 5.0, 10.0),
                      title: str | None = None):
    """The least jerk (m/s^3) of a map that carries it (``least_jerk_mps3``): feasible cells
    (0) green, the others shaded by their least jerk on a colour bar, cells without an
    answer hatched grey, contour lines at ``levels``."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    plt = pyplot()
    z = np.asarray(m.fields["least_jerk_mps3"], float)
    x, y = m.speed_kmh, m.values
    ex, ey = cell_edges(x), cell_edges(y)
    fig, ax = plt.subplots(figsize=(10.0, 5.4), dpi=110)
    top = max(float(np.nanmax(z)) if np.isfinite(z).any() else 0.0, levels[-1] * 1.5)
    bounds = [0.0, *levels, top]
    cmap = plt.get_cmap("YlOrRd", len(bounds) - 1)
    pos = np.ma.masked_where(~(z > 0), z)
    mesh = ax.pcolormesh(ex, ey, pos.T, cmap=cmap, norm=BoundaryNorm(bounds, cmap.N),
                         shading="flat", gid="least-jerk")
    zero = np.ma.masked_where(~(z == 0), np.ones_like(z))
    ax.pcolormesh(ex, ey, zero.T, cmap="Greens", vmin=0, vmax=1.6, shading="flat",
                  gid="no-jerk")
    none = np.isnan(z)
    if none.any():
        ax.pcolormesh(ex, ey, np.ma.masked_where(~none, none.astype(float)).T,
                      cmap=ListedColormap(["0.85"]), shading="flat", gid="none-found")
        ax.pcolor(ex, ey, np.ma.masked_where(~none, none.astype(float)).T, facecolor="none",
                  edgecolor="0.4", hatch="///", lw=0.0)
    if len(x) > 1 and len(y) > 1 and np.isfinite(z).sum() > 3:
        cs = ax.contour(x, y, np.where(np.isnan(z), np.nan, z).T, levels=list(levels),
                        colors="black", linewidths=1.0)
        ax.clabel(cs, fmt=lambda v: f"{v:g} m/s³", fontsize=7)
    cb = fig.colorbar(mesh, ax=ax, pad=0.02)
    cb.set_label("least peak vehicle jerk (m/s³), a local optimum")
    handles = [Patch(facecolor=plt.get_cmap("Greens")(1 / 1.6), label="no-jerk shift (0)"),
               Patch(facecolor="0.85", hatch="///", edgecolor="0.4", label="none found")]
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
    ax.set_xlabel("vehicle speed at the start of the shift (km/h)")
    ax.set_ylabel("vehicle acceleration (m/s²)" if m.axis == "accel_mps2"
                  else "driver torque demand (% of the motor torque available)")
    ax.set_title(title or f"{m.architecture}, shift {m.shift}: least peak vehicle jerk "
                          "(optimal-control oracle)", fontsize=10)
    ax.set_xlim(ex[0], ex[-1])
    ax.set_ylim(ey[0], ey[-1])
    fig.tight_layout()
    return fig
