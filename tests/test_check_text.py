"""``gearsym check``'s text says what each figure is: label, unit, and what it belongs to; a
scenario blocked before the theorem applies says what blocks it."""

from __future__ import annotations

import json
import re

import pytest

from gearsym.cli import main

UNIT = re.compile(r": (-?\d[\d.e+-]*) (kW|W|N m|N m/s|rad/s|s)$")
WORDS = ("unlimited", "none (", "never (", "speed limit", "power limit", "stall", "torque",
         "rate-limited", "linear")  # the transfer shape (transfer_profile)


def check(capsys, *argv):
    assert main(["check", *argv]) == 0
    text = capsys.readouterr().out
    assert main(["check", *argv, "--format", "json"]) == 0
    return text, json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("argv", [
    ("dct-owc", "--shift", "up", "--speed", "65", "--accel", "1.0"),
    ("dct", "--shift", "up", "--speed", "65", "--accel", "1.0", "--transfer-time", "1.2"),
    ("dbt", "--shift", "down", "--speed", "18", "--accel", "1.0"),
    ("dct", "--shift", "down", "--speed", "45", "--accel", "-1.5"),
])
def test_every_figure_has_a_label_and_a_unit(capsys, argv):
    text, data = check(capsys, *argv)
    figures = text.splitlines()[3:]
    assert figures
    for line in figures:
        assert " = " not in line  # not a bare key = value
        label, _, value = line.strip().rpartition(": ")
        assert len(label.split()) >= 2, line
        assert UNIT.search(line) or value.startswith(WORDS), line


def test_a_negative_delta_s_names_the_delta_m_it_comes_from(capsys):
    # The paper's linear ramp over 1.2 s reverses the clutch (a faster transfer would not).
    text, data = check(capsys, "dct", "--shift", "up", "--speed", "65", "--accel", "1.0",
                       "--transfer-time", "1.2", "--transfer-profile", "linear")
    assert data["feasible"] is False and data["delta_s_rad_s"] < 0
    (line,) = [ln for ln in text.splitlines() if ln.strip().startswith("Delta_S")]
    from_dm = float(re.search(r"largest Delta_M, (-?[\d.]+) rad/s", line).group(1))
    assert from_dm == pytest.approx(data["delta_m_max_rad_s"], abs=0.05)
    assert float(UNIT.search(line).group(1)) == pytest.approx(data["delta_s_rad_s"], rel=1e-3)


@pytest.mark.parametrize("argv, blocked", [
    (("dct", "--shift", "up", "--speed", "150", "--accel", "0.5"), "motor speed limit"),
    (("dct", "--shift", "up", "--speed", "65", "--accel", "2.5"), "torque demand over 100 %"),
    (("dct", "--shift", "down", "--speed", "100", "--accel", "1.0"),
     "torque demand over 100 %"),
])
def test_a_blocked_scenario_says_what_blocks_it(capsys, argv, blocked):
    text, data = check(capsys, *argv)
    assert data["feasible"] is False and data["blocked_by"] == blocked
    assert data["theorem"] in ("2", "3")  # the contract's key keeps the theorem's name
    verdict = text.splitlines()[1]
    assert verdict == f"no-jerk gearshift: NOT feasible ({blocked})"
    assert "Theorem" not in verdict
    assert "delta_m" not in text.lower() and "Delta_S" not in text
