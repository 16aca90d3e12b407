"""examples/two_speed_planetary.ipynb runs top to bottom (nbclient), and what it prints is
right: the ratios against the planetary hand formula, the verdict against ``gearsym check``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "two_speed_planetary.ipynb"


def _text(cell) -> str:
    return "".join(o.get("text", "") for o in cell.get("outputs", []) if o.get("name") == "stdout")


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {
                                         "path": str(tmp_path_factory.mktemp("nb"))}})
    client.execute()  # raises CellExecutionError if any cell fails
    return nb


def test_every_code_cell_ran_without_error(executed):
    code = [c for c in executed.cells if c.cell_type == "code"]
    assert code and all(c.get("execution_count") for c in code)
    assert not [o for c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
    images = [o for c in code for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert images  # the figure is inline
    maths = [o for c in code for o in c.get("outputs", []) if "text/latex" in o.get("data", {})]
    assert any(r"\beta_1" in o["data"]["text/latex"] for o in maths)


def test_ratios_are_the_planetary_hand_formula(executed):
    # Gear 1 (B1 holds the ring): (1 + b2)/(1 + b1); gear 2 (B2 holds the sun):
    # b1 (1 + b2) / (b2 (1 + b1)); b1 = 2.5, b2 = 5 in the notebook's file.
    out = next(_text(c) for c in executed.cells if "gear 1:" in _text(c))
    values = dict(re.findall(r"gear (\d): .* = ([\d.]+)", out))
    b1, b2 = 2.5, 5.0
    assert float(values["1"]) == pytest.approx((1 + b2) / (1 + b1), abs=1e-4)
    assert float(values["2"]) == pytest.approx(b1 * (1 + b2) / (b2 * (1 + b1)), abs=1e-4)


def test_the_notebooks_verdict_is_the_command_lines(executed, tmp_path, capsys):
    from gearsym.cli import main

    src = executed.cells[2].source
    toml = src.split('TOPOLOGY = """', 1)[1].split('"""', 1)[0]
    path = tmp_path / "my_dbt.toml"
    path.write_text(toml)
    assert main(["check", str(path), "--shift", "1:2", "--speed", "65", "--accel", "1.1",
                 "--format", "json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    out = next(_text(c) for c in executed.cells if "feasible:" in _text(c))
    assert f"feasible: {cli['feasible']} (Theorem {cli['theorem']})" in out


def test_the_notebooks_map_is_check_at_its_cells(executed, tmp_path):
    """The map cell's coverage is the share of its grid where `gearsym.check` says feasible
    (checked on the grid's corners and centre, and the printed figure recomputed)."""
    import gearsym

    src = executed.cells[2].source
    toml = src.split('TOPOLOGY = """', 1)[1].split('"""', 1)[0]
    path = tmp_path / "my_dbt.toml"
    path.write_text(toml)
    m = gearsym.map(str(path), "1:2", speed_kmh=(20, 120, 21), accel=(0, 2.5, 11))
    speeds, accels = np.linspace(20, 120, 21), np.linspace(0, 2.5, 11)
    for i, j in ((0, 0), (20, 10), (10, 5), (0, 10), (20, 0)):
        v = gearsym.check(str(path), "1:2", speed_kmh=speeds[i], accel=accels[j])
        cell = m.feasible[i, j]
        assert (v.feasible is None and np.isnan(cell)) or cell == float(bool(v.feasible))
    out = next(_text(c) for c in executed.cells if "of the grid" in _text(c))
    assert f"feasible on {100 * m.coverage:.0f} % of the grid" in out


def test_the_notebook_uses_the_public_api_only(executed):
    """No internal module (numeric.setup, numeric.check, paper.plots, ...) in a code cell:
    the notebook teaches gearsym.check, gearsym.map, gearsym.boundary, gearsym.trajectory."""
    code = "\n".join(c.source for c in executed.cells if c.cell_type == "code")
    assert not re.search(r"gearsym\.(numeric|paper)\b", code)
    for name in ("gearsym.check(", "gearsym.map(", "gearsym.boundary(", "gearsym.trajectory("):
        assert name in code, name


def test_the_notebook_explains_the_verdict_and_what_makes_it_feasible(executed, tmp_path):
    """After the verdict the notebook says why (Theorem 2: Delta_S reverses in the theorem's
    transfer, which on this planetary is no proof: no verdict) and shows two changes that make
    the shift feasible: the largest feasible acceleration (check on either side of it,
    recomputed here) and a stronger motor; the trajectory with that motor never saturates,
    with the paper's 200 kW it does. The
    example is 65 km/h and 1.1 m/s^2 (1 m/s^2 became feasible with Theorem 2's best
    transfer, issue 15.3): check's Delta_S ends negative at 200 kW and positive
    at 250 kW."""
    import gearsym

    text = "\n".join(c.source for c in executed.cells if c.cell_type == "markdown")
    assert "Why not" in text and "What makes it feasible" in text and "Delta_S" in text
    src = executed.cells[2].source
    toml = src.split('TOPOLOGY = """', 1)[1].split('"""', 1)[0]
    path = tmp_path / "my_dbt.toml"
    path.write_text(toml)
    out = next(_text(c) for c in executed.cells if "largest feasible acceleration" in _text(c))
    a_max = float(re.search(r"at 65 km/h: ([\d.]+) m/s\^2", out).group(1))
    assert gearsym.check(str(path), "1:2", speed_kmh=65, accel=a_max - 0.01).feasible is True
    above = gearsym.check(str(path), "1:2", speed_kmh=65, accel=a_max + 0.01)
    # not feasible, or no verdict where no transfer is proved the best (docs/theorem2.md)
    assert above.feasible is False or (
        above.feasible is None
        and above.values["premise_failed"] == "on_coming_torque_independent_of_input")
    weak = gearsym.check(str(path), "1:2", speed_kmh=65, accel=1.1)
    strong = gearsym.check(str(path), "1:2", speed_kmh=65, accel=1.1, params={"P_max": 250e3})
    # the theorem's transfer reverses Delta_S, but on this planetary no transfer is proved the
    # best: no verdict, not "not feasible" (docs/theorem2.md)
    assert weak.feasible is None and weak.theorem == "2" and a_max < 1.1
    assert weak.values["premise_failed"] == "on_coming_torque_independent_of_input"
    assert weak.values["delta_s_rad_s"] < 0 < strong.values["delta_s_rad_s"]
    assert strong.feasible is True
    assert "1.1 m/s^2 with a 250 kW motor instead of 200 kW: feasible = True" in out
    sat = next(_text(c) for c in executed.cells if "saturated for" in _text(c))
    got = dict(re.findall(r"(\d+) kW: motor saturated for ([\d.]+) s", sat))
    assert float(got["200"]) > 0 and float(got["250"]) == 0.0
