"""docs/topology-format.md and docs/vehicle-format.md are the project's own reference: their
examples are valid and say what they claim, and no page sends a user outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

import sympy as sp

import gearsym
from gearsym.numeric.vehicle import KEYS, load_vehicle
from gearsym.symbolic.model import analyze

ROOT = Path(__file__).resolve().parent.parent
TOPOLOGY = (ROOT / "docs" / "topology-format.md").read_text(encoding="utf-8")
VEHICLE = (ROOT / "docs" / "vehicle-format.md").read_text(encoding="utf-8")


def _toml_blocks(text: str) -> list[str]:
    return re.findall(r"```toml\n(.*?)```", text, flags=re.S)


def test_no_page_points_outside_the_repository() -> None:
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        assert "../shared" not in page.read_text(encoding="utf-8"), page


def test_full_examples_are_valid_and_give_their_ratios() -> None:
    full = [b for b in _toml_blocks(TOPOLOGY) if b.startswith("name =")]
    assert len(full) == 2
    first = analyze(gearsym.parse(full[0], "docs example 1"))
    beta = first.topology.symbols["beta"]
    # Gear 1 holds the ring: omega_sun = (1 + beta) omega_carrier; gear 2 locks the set.
    assert [sp.simplify(g.ratio - r) for g, r in zip(first.gears, (1 + beta, 1))] == [0, 0]
    dct = analyze(gearsym.parse(full[1], "docs example 2"))
    builtin = analyze(gearsym.load("dct"))
    assert [g.ratio for g in dct.gears] == [g.ratio for g in builtin.gears]
    assert dct.shifts["1:2"].coefficients == builtin.shifts["1:2"].coefficients


def test_every_vehicle_key_is_documented_and_the_example_is_the_default(tmp_path: Path) -> None:
    for key in KEYS:
        assert f"| `{key}` |" in VEHICLE, key
    (example,) = _toml_blocks(VEHICLE)
    path = tmp_path / "v.toml"
    path.write_text(example, encoding="utf-8")
    assert load_vehicle(str(path)) == load_vehicle(None)


def test_every_top_level_key_is_documented() -> None:
    from gearsym.symbolic import topology

    for key in topology.TOP_KEYS:
        assert f"`{key}`" in TOPOLOGY or f"`[{key}]`" in TOPOLOGY or f"`[[{key}]]`" in TOPOLOGY
