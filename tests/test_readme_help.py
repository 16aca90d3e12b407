"""README's command-line section against each command's ``--help`` (what README claims must be
what the parser accepts)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from gearsym.cli import build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def section(title: str) -> str:
    start = README.index(f"## {title}")
    end = README.find("\n## ", start + 3)
    return README[start:end if end > 0 else None]


def options(p: argparse.ArgumentParser) -> set[str]:
    return {s for a in p._actions for s in a.option_strings}


def test_readme_names_the_commands_without_set_and_json():
    text = " ".join(section("The command line").split())
    m = re.search(r"Every command but ((?:`[a-z]+`(?:, | and )?)+) takes `--set NAME=VALUE`", text)
    assert m, "README no longer says which commands take --set and --format json"
    excluded = set(re.findall(r"`([a-z]+)`", m.group(1)))
    cmds = commands()
    assert excluded <= set(cmds)
    for name, p in cmds.items():
        help_text = p.format_help()
        takes_set = "--set" in options(p)
        takes_json = "--format" in options(p) and "json" in help_text
        assert (takes_set and takes_json) == (name not in excluded), name


def test_every_option_in_readme_examples_exists():
    cmds = commands()
    used = re.findall(r"^\$ gearsym (\w+)([^\n#]*)", README, flags=re.M)
    assert len(used) >= 10
    for cmd, rest in used:
        assert cmd in cmds, cmd
        for opt in re.findall(r"(?<!\S)(--[a-z-]+)", rest):
            assert opt in options(cmds[cmd]), (cmd, opt)


def test_reproduce_help_lists_what_readme_says_it_writes():
    intro = README[:README.index("## The command line")]
    claimed = set(re.findall(r"\b(T0\d|LIM\w+|MAP\d)\b", intro))
    assert {"T01", "LIM2", "LIMdownshift", "MAP1", "MAP2"} <= claimed
    help_text = " ".join(commands()["reproduce"].format_help().split())
    for name in claimed:
        assert name in help_text, name
    for table in re.findall(r"Tables? ([\d ,and]+)", intro)[0].replace("and", ",").split(","):
        if table.strip():
            assert re.search(rf"Tables? [\d, and]*\b{table.strip()}\b", help_text), table


@pytest.mark.parametrize("name", sorted(commands()))
def test_every_option_has_help(name):
    for a in commands()[name]._actions:
        if a.option_strings and a.dest != "help":
            assert a.help and a.help.strip(), (name, a.option_strings)
    for a in commands()[name]._actions:
        if a.dest in ("speed", "accel", "transfer_time"):
            assert re.search(r"km/h|m/s\^2|, s\b", a.help), (name, a.dest, a.help)


def test_every_folder_of_the_package_is_listed_so_setuptools_stays_quiet():
    # setuptools warns (~25 lines each) for every importable folder `packages` leaves out.
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    root = Path(__file__).resolve().parents[1]
    cfg = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = set()
    for base, prefix in ((root / "src" / "gearsym", "gearsym"),
                         (root / "generated", "gearsym.generated")):
        for d in [base, *(p for p in base.rglob("*") if p.is_dir())]:
            if d.name == "__pycache__" or not any(f.is_file() for f in d.iterdir()):
                continue
            rel = d.relative_to(base).parts
            found.add(".".join((prefix, *rel)))
    assert found == listed


@pytest.mark.parametrize("argv, suggestion", [
    (["ratios", "dbtt"], "did you mean 'dbt'?"),
    (["coeffs", "dbt", "--set", "I_rr=0"], "did you mean 'I_r'?"),
    (["check", "dct", "--shift", "upp", "--speed", "50", "--accel", "1"], "did you mean 'up'?"),
    (["check", "dct", "--shift", "up", "--speed", "50", "--accel", "1", "--set", "P_maxx=1"],
     "did you mean 'P_max'?"),
    (["coeffs", "dbt", "--shift", "1:22"], "did you mean '2'?"),
])
def test_unknown_names_get_did_you_mean(capsys, argv, suggestion):
    from gearsym.cli import main

    assert main(argv) == 2
    assert suggestion in capsys.readouterr().err
