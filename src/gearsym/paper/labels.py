"""Labels that do not cross curves: try a few placements around a point and keep the first
whose text box no line of the axes passes through (MAP1, MAP2)."""

from __future__ import annotations

import numpy as np
from matplotlib.transforms import Bbox

# (dx, dy) in points, horizontal and vertical alignment of the text at that offset.
CANDIDATES = ((7, -7, "left", "top"), (7, 7, "left", "bottom"), (-7, 7, "right", "bottom"),
              (-7, -7, "right", "top"), (7, -20, "left", "top"), (-7, -20, "right", "top"),
              (7, 20, "left", "bottom"), (-7, 20, "right", "bottom"),
              (0, -9, "center", "top"), (0, 9, "center", "bottom"),
              (0, -24, "center", "top"), (0, 24, "center", "bottom"))


def _renderer(ax):
    fig = ax.figure
    if fig.canvas is None or not hasattr(fig.canvas, "get_renderer"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        FigureCanvasAgg(fig)
    return fig.canvas.get_renderer()


def crossings(ax, bbox: Bbox, skip=()) -> list[str]:
    """The lines of ``ax`` (by gid or label) that pass through the display-space ``bbox``."""
    hit = []
    for line in ax.lines:
        if line in skip:
            continue
        path = line.get_transform().transform_path(line.get_path())
        if line.get_linestyle() in ("None", "none", " ", ""):
            if any(bbox.contains(x, y) for x, y in path.vertices):
                hit.append(line.get_gid() or line.get_label())
        elif path.intersects_bbox(bbox, filled=False):
            hit.append(line.get_gid() or line.get_label())
    return hit


def annotate_clear(ax, text: str, xy: tuple[float, float], skip=(), **kw):
    """``ax.annotate(text, xy)`` at the first candidate offset where the label's box (padded by
    2 points) crosses no line and stays inside the axes; the first candidate if none does."""
    renderer = _renderer(ax)
    inside = ax.get_window_extent(renderer)
    best = None
    texts = [text] + ([text.replace(", ", "\n", 1)] if ", " in text else [])
    for text, (dx, dy, ha, va) in ((t, c) for t in texts for c in CANDIDATES):
        ann = ax.annotate(text, xy, xytext=(dx, dy), textcoords="offset points", ha=ha, va=va,
                          **kw)
        box = ann.get_window_extent(renderer)
        pad = 2 * ax.figure.dpi / 72
        box = Bbox.from_extents(box.x0 - pad, box.y0 - pad, box.x1 + pad, box.y1 + pad)
        ok = not crossings(ax, box, skip) and inside.contains(box.x0, box.y0) and \
            inside.contains(box.x1, box.y1)
        if ok:
            if best is not None:
                best.remove()
            return ann
        if best is None:
            best = ann
        else:
            ann.remove()
    return best


def sample_points(line, n: int = 2000) -> np.ndarray:
    """A line's path in display coordinates, resampled densely (for tests)."""
    xy = line.get_transform().transform(np.column_stack(line.get_data()))
    seg = np.linspace(0, 1, n)
    s = np.r_[0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
    if s[-1] == 0:
        return xy
    return np.column_stack([np.interp(seg * s[-1], s, xy[:, i]) for i in range(2)])
