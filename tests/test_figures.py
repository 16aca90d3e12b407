"""The figures read like the paper's: legends off the traces, the paper's T_1/T_2, marks on
LIM2 and LIMdownshift, MAP labels clear of the curves. Checked on the drawn artists' geometry
(display coordinates), not on pixels."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from gearsym.cli import main
from gearsym.numeric import trajectory
from gearsym.numeric.setup import setup
from gearsym.paper import limits, motor_selection, plots
from gearsym.paper.labels import sample_points


def _renderer(fig):
    fig.canvas.draw()
    return fig.canvas.get_renderer()


@pytest.fixture(scope="module")
def t07_figure():
    s = setup("dct", "down", 18.0, accel=1.0)  # the paper's scenario 2 (T07)
    tr = trajectory.for_setup(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    return tr, plots.trajectory_figure(tr)


def test_trajectory_legends_do_not_cover_the_traces(t07_figure):
    _, fig = t07_figure
    r = _renderer(fig)
    for ax in fig.axes:
        legend = ax.get_legend().get_window_extent(r)
        frame = ax.get_window_extent(r)
        assert not legend.overlaps(frame), (legend, frame)
        assert fig.bbox.contains(legend.x1 - 1, legend.y0 + 1)  # and stays on the figure


def test_trajectory_uses_the_papers_T1_T2(t07_figure):
    tr, fig = t07_figure
    assert tr.shift == "2:1"
    lines = {line.get_label(): line for line in fig.axes[0].lines}
    off = next(lb for lb, ln in lines.items() if np.array_equal(ln.get_ydata(), tr.T_A))
    on = next(lb for lb, ln in lines.items() if np.array_equal(ln.get_ydata(), tr.T_B))
    assert off.startswith("$T_{2}$") and on.startswith("$T_{1}$")  # gear 2's element is off
    assert not any("T_A" in lb or "T_B" in lb for lb in lines)


def test_trajectory_on_a_users_file_is_titled_by_the_file(monkeypatch, tmp_path, capsys):
    seen = []
    real_save = plots.save
    monkeypatch.setattr(plots, "save", lambda fig, out, stem: (
        seen.append(fig.axes[0].get_title()), real_save(fig, out, stem))[1])
    assert main(["trajectory", "docs/topologies/simpson.toml", "--shift", "up", "--speed",
                 "40", "--accel", "1", "--out", str(tmp_path)]) == 0
    (title,) = seen
    assert title.startswith("simpson.toml, shift 1:2, 40 km/h")
    assert not title.startswith("T0")


def test_lim2_marks_negative_delta_s_and_the_largest_reachable_delta_m():
    d = limits.lim2(n=9)
    fig = plots.lim2_figure(d)
    ax = fig.axes[0]
    (vline,) = [ln for ln in ax.lines if ln.get_gid() == "delta-m-max"]
    assert vline.get_xdata()[0] == pytest.approx(d["delta_m_max"])
    assert ax.get_xlim()[1] > d["delta_m_max"]  # the unreachable side is visible
    (neg,) = [p for p in ax.patches if p.get_gid() == "delta-s-negative"]
    ys = neg.get_path().vertices[:, 1]
    y0, y1 = neg.get_transform().transform([[0, ys.min()], [0, ys.max()]])[:, 1]
    lo, top = ax.transData.transform([[0, ax.get_ylim()[0]], [0, 0]])[:, 1]
    assert y1 == pytest.approx(top, abs=0.5) and y0 <= lo + 0.5  # all of Delta_S < 0
    most_negative = min(float(np.min(v)) for v in d["delta_s"].values())
    assert ax.get_ylim()[0] < most_negative < 0


def test_lim_downshift_spans_its_range_and_shades_where_the_motor_never_syncs():
    accels = np.linspace(0.1, 3.0, 30)
    d = limits.lim_downshift(accels=accels)
    fig = plots.lim_downshift_figure(d)
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    assert lo <= accels[0] and hi >= accels[-1]
    for arch, ts in d["t_s"].items():
        never = ~np.isfinite(ts)
        assert never.any() and (~never).any()  # both parts exist at 18 km/h
        spans = [p.get_transform().transform(p.get_path().vertices)[:, 0]
                 for p in ax.patches if p.get_gid() == f"never-{arch}"]
        spans = [(x.min(), x.max()) for x in spans]
        px = ax.transData.transform(np.column_stack([accels, 0 * accels]))[:, 0]
        inside = np.array([any(a0 <= x <= a1 for a0, a1 in spans) for x in px])
        assert np.array_equal(inside, never), arch


@pytest.mark.parametrize("which", [0, 1])
def test_map_labels_cross_no_curve(which):
    designs = motor_selection.paper_designs()
    veh = motor_selection.gross()
    fig = Figure(figsize=(7.6, 4.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    motor_selection.plot_motor_map(veh, designs[which]["ratios"], designs[which]["motor"],
                                   motor_selection.PAPER_SPECS, ax)
    r = _renderer(fig)
    labels = [t for t in ax.texts if (t.get_gid() or "").startswith("spec-label-")]
    assert len(labels) == len(motor_selection.PAPER_SPECS)
    frame = ax.get_window_extent(r)
    for text in labels:
        box = text.get_window_extent(r)
        assert frame.contains(box.x0, box.y0) and frame.contains(box.x1, box.y1)
        for line in ax.lines:
            if line.get_linestyle() in ("None", "none"):
                continue
            pts = sample_points(line, 5000)
            hit = (pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (
                pts[:, 1] < box.y1)
            assert not hit.any(), (text.get_text(), line.get_gid() or line.get_label())
    legend = ax.get_legend().get_window_extent(r)
    assert not legend.overlaps(frame)


def test_lim_figures_keep_legends_off_the_axes():
    d1 = limits.lim1()
    d2 = limits.lim2(n=5)
    for fig in (plots.lim1_figure(d1), plots.lim2_figure(d2)):
        r = _renderer(fig)
        (ax,) = fig.axes
        legend = (fig.legends or [ax.get_legend()])[0].get_window_extent(r)
        assert not legend.overlaps(ax.get_window_extent(r))
