"""The figure of ``gearsym map`` (issue 20.3): every region's colour is in the legend (no-verdict
cells too), every binding of envelope.BINDINGS has a colour of its own (a binding added later
too), the legend sits beside the axes, "demand over 100 %" is not shaded white, and the
paper's scenarios are marked only on the paper's architectures and shifts. Checked on the
drawn artists (mesh face colours, legend handles, display boxes)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from matplotlib.colors import to_hex, to_rgb

import gearsym
from gearsym.numeric import envelope
from gearsym.paper import map_figure


@dataclass
class FakeMap:
    """What map_figure reads of a ShiftMap, with any bindings (also ones CODES lacks)."""

    binding: np.ndarray
    feasible: np.ndarray
    architecture: str = "my-gearbox"
    shift: str = "2:3"
    axis: str = "accel_mps2"
    paper_vehicle: bool = True
    upshift: bool = True
    boundary: dict | None = None
    speed_kmh: np.ndarray = field(default_factory=lambda: np.array([]))
    values: np.ndarray = field(default_factory=lambda: np.array([]))

    def __post_init__(self):
        n, k = self.binding.shape
        self.speed_kmh = np.linspace(5.0, 120.0, n)
        self.values = np.linspace(0.0, 3.0, k)
        self.fields = {"feasible": self.feasible}

    def __getitem__(self, name):
        return {"binding": self.binding}[name]

    @property
    def coverage(self) -> float:
        return float(np.mean(self.feasible == 1.0))


def _every_binding_map(extra: tuple[str, ...] = ()) -> FakeMap:
    """Two rows per binding (feasible where 'none'), and one row of no verdict per binding."""
    names = [*envelope.BINDINGS, *extra]
    rows, feas = [], []
    for k in names:
        rows += [[k] * 6, [k] * 6]
        feas += [[1.0 if k == "none" else 0.0] * 6] * 2
        rows.append([k] * 6)
        feas.append([np.nan] * 6)
    return FakeMap(np.array(rows, dtype=object).astype(str), np.array(feas))


def _mesh_colours(ax) -> np.ndarray:
    (mesh,) = [c for c in ax.collections if c.get_gid() == "regions"]
    rgba = mesh.get_facecolors()
    return np.array([to_hex(c) for c in rgba]).reshape(len(ax._fake.values),
                                                       len(ax._fake.speed_kmh))


def _draw(m):
    fig = map_figure.map_figure(m)
    fig.canvas.draw()
    ax = fig.axes[0]
    ax._fake = m
    return fig, ax


def _legend_colours(ax) -> dict[str, str]:
    leg = ax.get_legend()
    return {t.get_text(): to_hex(h.get_facecolor()) for t, h in
            zip(leg.get_texts(), leg.legend_handles) if hasattr(h, "get_hatch")}


def test_every_binding_has_its_own_colour_and_a_new_one_gets_one_too(monkeypatch):
    table = map_figure.colours()
    assert set(table) == set(envelope.BINDINGS)
    assert len(set(table.values())) == len(table)
    monkeypatch.setitem(envelope.BINDINGS, "gear C overheats", "a binding added later")
    monkeypatch.setitem(envelope.BINDINGS, "clutch wears out", "another one")
    table2 = map_figure.colours()
    assert {k: table2[k] for k in table} == table  # the known ones keep their colours
    assert len(set(table2.values())) == len(table2)


def test_demand_over_100_percent_is_not_white():
    r, g, b = to_rgb(map_figure.colours()["demand over 100 %"])
    assert 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.7


def test_every_region_is_in_the_legend_with_its_cells_colour(monkeypatch):
    """A map where every binding (and one no one knew of) decides some cells and has
    no-verdict cells: each cell's colour in the mesh is its legend entry's colour, and the
    legend has no colour the mesh lacks."""
    monkeypatch.setitem(envelope.BINDINGS, "gear C overheats", "a binding added later")
    m = _every_binding_map()
    fig, ax = _draw(m)
    mesh = _mesh_colours(ax).T  # [speed, value] like the fields
    legend = _legend_colours(ax)
    for k in envelope.BINDINGS:
        label = map_figure.LABELS.get(k, k)
        rows = np.nonzero((m.binding == k).all(axis=1))[0]
        decided = [i for i in rows if not np.isnan(m.feasible[i]).any()]
        nov = [i for i in rows if np.isnan(m.feasible[i]).all()]
        assert {mesh[i, j] for i in decided for j in range(6)} == {legend[label]}, k
        nv_label = "no verdict" if k in ("none", "premise") else f"no verdict ({label})"
        assert {mesh[i, j] for i in nov for j in range(6)} == {legend[nv_label]}, k
    assert set(legend.values()) == set(mesh.ravel())
    # Regions that look alike are told apart: no two legend entries share a colour.
    assert len(set(legend.values())) == len(legend)
    # no-verdict cells are hatched on top of their colour
    (hatch,) = [c for c in ax.collections if c.get_gid() == "no-verdict"]
    assert hatch.get_hatch() == "///"
    r = fig.canvas.get_renderer()
    assert not ax.get_legend().get_window_extent(r).overlaps(ax.get_window_extent(r))
    assert fig.get_window_extent(r).contains(*ax.get_legend().get_window_extent(r).p1)


@pytest.mark.parametrize("arch, shift, paper_vehicle, marked", [
    ("dct", "1:2", True, True), ("dbt", "2:1", True, True),
    ("my-gearbox", "2:3", True, False),      # a user's 2:3 map of another gearbox
    ("zf8hp", "1:2", True, False),           # another gearbox's 1:2
    ("dct", "1:2", False, False),            # the paper's gearbox with another vehicle
])
def test_paper_scenarios_only_on_the_papers_architectures_and_shifts(arch, shift,
                                                                     paper_vehicle, marked):
    m = _every_binding_map()
    m.architecture, m.shift, m.paper_vehicle = arch, shift, paper_vehicle
    m.upshift = shift != "2:1"
    m.values = np.linspace(-2.0, 3.0, m.binding.shape[1])
    _, ax = _draw(m)
    stars = [ln for ln in ax.lines if (ln.get_gid() or "").startswith("paper-scenario")]
    assert bool(stars) == marked
    if marked:  # Table 3: scenario 1 is the upshift at 65 km/h, 1 m/s^2; 2 and 3 downshifts
        want = {"1:2": {"paper-scenario-1": (65.0, 1.0)},
                "2:1": {"paper-scenario-2": (18.0, 1.0), "paper-scenario-3": (45.0, -1.5)}}
        got = {ln.get_gid(): (ln.get_xdata()[0], ln.get_ydata()[0]) for ln in stars}
        assert got == want[shift]


def test_a_real_map_legend_names_each_region_it_draws():
    m = gearsym.map("dbt", "2:1", speed_kmh=(5, 120, 24), accel=(-3, 3, 25))
    fig, ax = _draw(m)
    keys = np.where(np.isnan(m.feasible), "nv", m["binding"])
    legend = _legend_colours(ax)
    mesh = _mesh_colours(ax).T
    for k in np.unique(m["binding"]):
        cells = (keys == k)
        if cells.any():
            assert set(mesh[cells]) == {legend[map_figure.LABELS.get(k, k)]}
    assert set(legend.values()) == set(mesh.ravel())
    lines = [ln for ln in ax.get_legend().get_lines()]
    assert any("feasibility boundary" in t.get_text() for t in ax.get_legend().get_texts())
    assert lines


def test_lim_downshift_never_sync_ranges_do_not_blend_and_the_caption_reads_the_curves():
    """Each architecture's never-synchronising range is hatched in its colour with no fill
    (two overlapping ranges cross-hatch; no blended colour the legend lacks), and the
    caption says of each t_s curve what the drawn curve does."""
    from matplotlib.colors import to_rgba

    from gearsym.paper import limits, plots

    d = limits.lim_downshift()
    fig = plots.lim_downshift_figure(d)
    ax = fig.axes[0]
    hatches = {}
    for p in ax.patches:
        arch = p.get_gid().removeprefix("never-")
        assert p.get_facecolor()[3] == 0.0  # no fill to blend
        hatches.setdefault(arch, set()).add(p.get_hatch())
        line = next(ln for ln in ax.lines if ln.get_gid() == f"t_s-{arch}")
        assert to_rgba(p.get_edgecolor())[:3] == to_rgba(line.get_color())[:3]
    assert set(hatches) == set(d["t_s"])
    assert all(len(h) == 1 for h in hatches.values())
    assert len({h.pop() for h in hatches.values()}) == len(d["t_s"])
    caption = limits.lim_downshift_caption(d)
    for arch in d["t_s"]:
        line = next(ln for ln in ax.lines if ln.get_gid() == f"t_s-{arch}")
        y = np.asarray(line.get_ydata(), float)
        x = np.asarray(line.get_xdata(), float)
        y_ok = y[np.isfinite(y)]
        part = caption.split(f"{arch}: ", 1)[1].split(f"; {'dbt' if arch == 'dct' else 'zz'}:")[0]
        if (np.diff(y_ok) > 0).all():
            assert part.startswith("t_s grows with a_r"), part
        else:
            low = int(np.argmin(y_ok))
            assert (np.diff(y_ok[: low + 1]) < 0).all() and (np.diff(y_ok[low:]) > 0).all()
            assert part.startswith(f"t_s falls as a_r grows up to {x[low]:.3g} m/s^2"), part
        first_never = x[np.flatnonzero(~np.isfinite(y))[0]]
        assert f"from {first_never:.3g} m/s^2 on the motor never synchronises" in part
    # The paper's dbt curve falls first: the old caption ("grows with a_r") said otherwise.
    assert "dbt: t_s falls" in caption
