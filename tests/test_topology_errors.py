"""Every rejection rule of the topology format (docs/topology-format.md).

One small bad file per rule in ``tests/bad/``; each must raise :class:`GearsymError` whose
message names the file, the offending key and (where there is one) the offending value.
Rules that need mechanics are checked by :func:`gearsym.model.analyze`, after the file has
passed the parser.
"""

from __future__ import annotations

import builtins
import os
from pathlib import Path

import pytest
import sympy
import sympy.parsing.sympy_parser

import gearsym
from gearsym import GearsymError
from gearsym.symbolic.model import analyze

ROOT = Path(__file__).resolve().parent.parent
BAD = Path(__file__).resolve().parent / "bad"
VALID = sorted((ROOT / "docs" / "topologies").glob("*.toml"))

NOT_ALLOWED = "is not allowed; expressions may contain only numbers"

# Rejected by the parser: (file stem, substrings the message must contain besides the path).
PARSE_ERRORS = [
    # Every shaft, element and parameter named anywhere is declared.
    ("undeclared_parameter",
     ["key 'shafts.input.inertia'", "'I_x'", "not declared in [parameters]"]),
    ("undeclared_parameter_final_drive",
     ["key 'final_drive'", "'2 * i_fd'", "uses 'i_fd', which is not declared"]),
    ("undeclared_shaft", ["key 'elements.C2.b' = 'g3'", "names no declared shaft"]),
    ("undeclared_shaft_brake", ["key 'elements.B2.shaft' = 'drum'", "names no declared shaft"]),
    ("undeclared_shaft_mesh", ["key 'mesh[1].b' = 'out'", "names no declared shaft"]),
    ("undeclared_shaft_planetary",
     ["key 'planetary.P1.carrier' = 'carrier'", "names no declared shaft"]),
    ("undeclared_element", ["key 'gears.2' = ['C3']", "'C3' is not a declared element"]),
    # Names are unique (across shafts, elements, parameters and planetary sets).
    ("duplicate_shaft_element",
     ["key 'elements.g1' = 'g1'", "already used by shaft 'g1'"]),
    ("duplicate_parameter_shaft",
     ["key 'shafts.i2' = 'i2'", "already used by parameter 'i2'"]),
    ("duplicate_parameter_element",
     ["key 'elements.i1' = 'i1'", "already used by parameter 'i1'"]),
    ("duplicate_planetary_shaft",
     ["key 'planetary[1].name' = 'sun'", "already used by shaft 'sun'"]),
    ("duplicate_planetary",
     ["key 'planetary[1].name' = 'P1'", "already used by planetary set 'P1'"]),
    ("duplicate_key", ["not valid TOML", "Cannot overwrite a value", "line 23",
                       "'C1 = { kind = \"clutch\", a = \"input\", b = \"g2\" }'"]),
    # Names are identifiers.
    ("non_identifier_shaft", ["key 'shafts.g-2' = 'g-2'", "must be an identifier"]),
    ("non_identifier_parameter", ["key 'parameters.2i' = '2i'", "must be an identifier"]),
    ("non_identifier_element", ["key 'elements.C 2' = 'C 2'", "must be an identifier"]),
    ("non_identifier_planetary", ["key 'planetary[1].name' = 'P.2'", "must be an identifier"]),
    # The housing (format v2): reserved, speed 0, never declared, never braked.
    ("housing_declared", ["key 'shafts.housing' = 'housing'", "already used by the housing"]),
    ("brake_on_housing", ["key 'elements.B2.shaft' = 'housing'", "cannot brake the housing"]),
    ("planetary_two_on_housing",
     ["key 'planetary.P1'", "three different shafts", "got housing, housing, input"]),
    ("clutch_housing_to_housing",
     ["key 'elements.C2' = 'housing'", "two different shafts"]),
    ("mesh_housing_to_housing", ["key 'mesh[0]' = 'housing'", "two different shafts"]),
    ("bad_topology_name", ["key 'name' = '2-speed'", "must match [A-Za-z][A-Za-z0-9_-]*"]),
    ("bad_topology_name_space", ["key 'name' = 'my dct'", "must match"]),
    ("missing_name", ["key 'name'", "is required"]),
    ("bad_gear_name", ["key 'gears.second gear' = 'second gear'", "a gear name must match"]),
    # Expressions: numbers, declared parameters, + - * / ** and parentheses, nothing else.
    ("expr_call", ["key 'shafts.input.inertia'", "\"__import__('os')\"", NOT_ALLOWED]),
    ("expr_attribute", ["key 'shafts.input.inertia'", "'I_m.real'", NOT_ALLOWED]),
    ("expr_lambda", ["key 'mesh[0].ratio'", "'lambda: i1'", NOT_ALLOWED]),
    ("expr_comparison", ["key 'mesh[0].ratio'", "'i1 > 0'", NOT_ALLOWED]),
    ("expr_subscript", ["key 'shafts.output.inertia'", "\"'abc'[0]\"", NOT_ALLOWED]),
    ("expr_string_literal", ["key 'shafts.output.inertia'", "\"'I_out'\"", NOT_ALLOWED]),
    ("expr_eval_name", ["key 'mesh[1].ratio'", "uses 'eval', which is not declared"]),
    ("expr_xor", ["key 'mesh[1].ratio'", "'i2 ^ 2'", NOT_ALLOWED]),
    ("expr_floor_division", ["key 'mesh[1].ratio'", "'i2 // 5'", NOT_ALLOWED]),
    ("expr_syntax", ["key 'mesh[1].ratio'", "'i2 *' is not a valid expression"]),
    ("expr_boolean", ["key 'shafts.input.inertia'", "got the boolean True"]),
    ("expr_big_exponent", ["key 'mesh[0].ratio'", "'i1 ** 100'", "between -16 and 16"]),
    ("expr_divide_by_zero", ["key 'mesh[0].ratio'", "'i1 / 0' divides by zero"]),
    ("expr_too_long", ["key 'mesh[0].ratio'", "longer than 500 characters"]),
    ("expr_infinite", ["key 'shafts.output.inertia' = inf", "not finite"]),
    ("expr_overflow_literal", ["key 'shafts.output.inertia' = '1e999'", "not finite"]),
    ("expr_not_a_string", ["key 'mesh[0].ratio'", "expected an expression string, got ['i1']"]),
    ("expr_pwned", ["key 'shafts.input.inertia'",
                    "\"__import__('os').system('touch /tmp/pwned')\"", NOT_ALLOWED]),
    # Roles: exactly one input and one output.
    ("missing_input_role", ["key 'shafts'", "role = 'input'", "found 0: none"]),
    ("duplicate_output_role", ["key 'shafts'", "role = 'output'", "found 2: output, g1"]),
    ("bad_role", ["key 'shafts.g1.role' = 'motor'", "role must be 'input' or 'output'"]),
    # Inertias, dampings and tooth counts are not negative; ratio or teeth, not both.
    ("negative_inertia", ["key 'shafts.g1.inertia' = -0.01", "must not be negative", "-1/100"]),
    ("negative_inertia_parameter",
     ["key 'shafts.ring.inertia' = 'I_r'", "must not be negative", "-3/100"]),
    ("negative_damping",
     ["key 'shafts.output.damping' = '-I_out'", "damping must not be negative", "-1/20"]),
    ("negative_teeth", ["key 'planetary.P1.teeth.sun' = -30", "positive integer"]),
    ("zero_teeth", ["key 'planetary.P2.teeth.ring' = 0", "positive integer"]),
    ("fractional_teeth", ["key 'planetary.P1.teeth.sun' = 30.5", "positive integer"]),
    ("string_teeth", ["key 'planetary.P1.teeth.sun' = '30'", "positive integer"]),
    ("missing_teeth", ["key 'planetary.P1.teeth.ring'", "positive integer"]),
    ("ratio_and_teeth", ["key 'planetary.P1'", "exactly one of 'ratio' and 'teeth'"]),
    ("neither_ratio_nor_teeth", ["key 'planetary.P2'", "exactly one of 'ratio' and 'teeth'"]),
    ("nonpositive_ratio",
     ["key 'planetary.P2.ratio' = '1 - beta2'", "must be positive", "it is -3"]),
    ("double_pinion_ratio_one",
     ["key 'planetary.P2.ratio' = {'sun': 40, 'ring': 40}", "ring/sun ratio 1"]),
    ("bad_planetary_type", ["key 'planetary.P2.type' = 'compound'", "'simple' or 'double-pinion'"]),
    ("planetary_repeated_shaft",
     ["key 'planetary.P2'", "three different shafts", "got ring, ring, output"]),
    ("planetary_missing_member", ["key 'planetary.P2.carrier'", "is required"]),
    ("planetary_not_array", ["key 'planetary'", "array of tables"]),
    ("mesh_same_shaft", ["key 'mesh[0]' = 'g1'", "two different shafts"]),
    ("mesh_zero_ratio", ["key 'mesh[0].ratio' = 'i1 - 2 * i2'", "must not be zero"]),
    ("mesh_missing_ratio", ["key 'mesh[1].ratio'", "is required"]),
    ("nonpositive_final_drive", ["key 'final_drive' = '-i1'", "must be positive"]),
    ("parameter_not_number", ["key 'parameters.I_m' = '0.3'", "must be a number"]),
    ("parameter_not_finite", ["key 'parameters.i2' = nan", "must be finite"]),
    ("title_not_string", ["key 'title' = 2", "expected a string"]),
    # Elements: a known kind with the shafts that kind takes.
    ("wrong_element_kind", ["key 'elements.B1.kind' = 'band'", "kind must be one of"]),
    ("missing_element_kind", ["key 'elements.B1.kind'", "kind must be one of"]),
    ("brake_without_shaft", ["key 'elements.B1.shaft'", "a brake needs a shaft"]),
    ("brake_with_clutch_keys",
     ["key 'elements.B1.a' = 'input'", "unknown key; allowed here: kind, shaft"]),
    ("clutch_without_b", ["key 'elements.C2.b'", "a clutch needs shafts a and b"]),
    ("clutch_with_shaft",
     ["key 'elements.C2.shaft' = 'g2'", "unknown key; allowed here: a, b, kind"]),
    ("clutch_to_itself", ["key 'elements.C2' = 'g2'", "two different shafts"]),
    ("element_not_table", ["key 'elements.C2' = 'clutch'", "expected a table"]),
    # Gears (the parser's part): lists of declared elements, each once.
    ("gear_element_twice", ["key 'gears.1' = ['C1', 'C1']", "listed twice"]),
    ("gear_not_list", ["key 'gears.1' = 'C1'", "expected a list of element names"]),
    ("no_gears", ["key 'gears' = {}", "at least one gear"]),
    # Unknown keys, anywhere.
    ("unknown_key_top", ["key 'colour' = 'red'", "unknown key"]),
    ("unknown_key_shaft", ["key 'shafts.g1.mass' = 0.1", "unknown key"]),
    ("unknown_key_element", ["key 'elements.C2.capacity' = 300", "unknown key"]),
    ("unknown_key_planetary", ["key 'planetary[1].pinions' = 3", "unknown key"]),
    ("unknown_key_mesh", ["key 'mesh[1].efficiency' = 0.98", "unknown key"]),
    ("unknown_key_teeth", ["key 'planetary.P1.teeth.planet' = 15", "unknown key"]),
    # Structure.
    ("invalid_toml", ["not valid TOML", "line 11", "'g1 = { inertia = \"I_m }'"]),
    ("missing_shafts", ["key 'shafts'", "is required"]),
    ("shafts_not_table", ["key 'shafts' = ['input', 'output']", "expected a table"]),
    ("shaft_not_table", ["key 'shafts.g1' = 0.1", "expected a table"]),
    ("elements_not_table", ["key 'elements' = 2", "expected a table"]),
]

# Pass the parser, rejected by gearsym.model.analyze (gears first, then every shift).
ANALYZE_ERRORS = [
    ("gear_two_dof",
     ["key 'gears.2' = ['CS']", "gear '2' leaves 2 degree(s) of freedom, 1 expected"]),
    ("gear_locked",
     ["key 'gears.2' = ['CS', 'BS', 'BR']", "gear '2' leaves 0 degree(s) of freedom"]),
    ("gear_output_held",
     ["key 'gears.2' = ['BS', 'BR']", "gear '2' holds the output shaft still"]),
    ("gear_input_held",
     ["key 'gears.2' = ['CS', 'BS']", "gear '2' holds the input shaft still"]),
    ("shift_not_independent",
     ["shift 1:2", "common elements ['C0'] locked", "input and output speeds are not independent",
      "independent speeds: x, output"]),
    ("shift_wrong_dof",
     ["shift 1:2", "common elements ['C1'] locked", "leaves 1 degree(s) of freedom, 2 expected"]),
    ("massless_shift",
     ["key 'shafts'", "mass matrix of shift 1:2 is not positive definite", "[[I_m, 0], [0, 0]]"]),
    ("massless_output", ["key 'shafts'", "input and output shafts' own inertias"]),
]

# Pass the parser and analyze (every single-transition shift is fine), rejected on request.
SHIFT_ERRORS = [
    ("shift_not_single_transition", "1:3",
     ["shift 1:3 is not a single transition", "gear '1' engages ['CS', 'BR']",
      "gear '3' engages ['CR', 'BS']"]),
]


def _path(stem: str) -> Path:
    path = BAD / f"{stem}.toml"
    assert path.is_file(), path
    return path


def _check(message: str, path: Path, expected: list[str]) -> None:
    assert str(path) in message
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"


@pytest.mark.parametrize(("stem", "expected"), PARSE_ERRORS, ids=[s for s, _ in PARSE_ERRORS])
def test_parser_rejects(stem: str, expected: list[str]) -> None:
    path = _path(stem)
    with pytest.raises(GearsymError) as info:
        gearsym.load(str(path))
    _check(str(info.value), path, expected)


@pytest.mark.parametrize(("stem", "expected"), ANALYZE_ERRORS,
                         ids=[s for s, _ in ANALYZE_ERRORS])
def test_analyze_rejects(stem: str, expected: list[str]) -> None:
    path = _path(stem)
    top = gearsym.load(str(path))  # the file itself is well-formed
    with pytest.raises(GearsymError) as info:
        analyze(top)
    _check(str(info.value), path, expected)


@pytest.mark.parametrize(("stem", "shift", "expected"), SHIFT_ERRORS,
                         ids=[s for s, _, _ in SHIFT_ERRORS])
def test_shift_rejects(stem: str, shift: str, expected: list[str]) -> None:
    path = _path(stem)
    analysis = analyze(gearsym.load(str(path)))  # every gear and single transition is fine
    assert shift not in analysis.shifts
    with pytest.raises(GearsymError) as info:
        analysis.shift(shift)
    _check(str(info.value), path, expected)


def test_every_bad_file_has_a_case() -> None:
    covered = {c[0] for c in PARSE_ERRORS + ANALYZE_ERRORS + SHIFT_ERRORS}
    on_disk = {p.stem for p in BAD.glob("*.toml")}
    assert on_disk == covered
    assert len(covered) == len(PARSE_ERRORS) + len(ANALYZE_ERRORS) + len(SHIFT_ERRORS)


def test_parse_string_names_its_source() -> None:
    text = _path("undeclared_parameter").read_text(encoding="utf-8")
    with pytest.raises(GearsymError, match=r"^my-label: key 'shafts\.input\.inertia'"):
        gearsym.parse(text, "my-label")


# --- parsing never evaluates file text -----------------------------------------------------


@pytest.fixture
def no_eval(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Make eval, sympify and parse_expr refuse (and record) every call during the test."""
    calls: list[str] = []

    def refuse(name: str):
        def spy(*args, **kwargs):
            calls.append(f"{name}{args[:1]!r}")
            raise AssertionError(f"{name} was called")
        return spy

    monkeypatch.setattr(builtins, "eval", refuse("eval"))
    monkeypatch.setattr(sympy, "sympify", refuse("sympify"))
    monkeypatch.setattr(sympy.parsing.sympy_parser, "parse_expr", refuse("parse_expr"))
    return calls


def test_pwned_file_is_rejected_and_not_run(no_eval: list[str]) -> None:
    marker = Path("/tmp/pwned")
    before = marker.stat().st_mtime_ns if marker.exists() else None
    path = _path("expr_pwned")
    with pytest.raises(GearsymError, match="is not allowed"):
        gearsym.load(str(path))
    after = marker.stat().st_mtime_ns if marker.exists() else None
    assert after == before, "the expression was executed"
    assert no_eval == []


@pytest.mark.parametrize("template", [
    "__import__('os').system('touch {marker}')",
    "open('{marker}', 'w')",
    "eval(\"open('{marker}', 'w')\")",
    "exec(\"open('{marker}', 'w')\")",
    "().__class__.__base__.__subclasses__()",
    "[open('{marker}', 'w') for I_m in [1]]",
    "(I_m := open('{marker}', 'w'))",
    "I_m if open('{marker}', 'w') else I_m",
])
def test_injection_is_rejected_without_eval(template: str, tmp_path: Path,
                                            no_eval: list[str]) -> None:
    marker = tmp_path / "pwned"
    expression = template.format(marker=marker).replace("\\", "\\\\").replace('"', '\\"')
    source = _path("expr_pwned").read_text(encoding="utf-8")
    bad = "inertia = \"__import__('os').system('touch /tmp/pwned')\""
    assert bad in source
    path = tmp_path / "injection.toml"
    path.write_text(source.replace(bad, f'inertia = "{expression}"'), encoding="utf-8")
    with pytest.raises(GearsymError) as info:
        gearsym.load(str(path))
    _check(str(info.value), path, ["key 'shafts.input.inertia'"])
    assert not marker.exists()
    assert no_eval == []


@pytest.mark.parametrize("arch", [*gearsym.BUILTINS, *(str(p) for p in VALID)])
def test_valid_files_parse_without_eval(arch: str, no_eval: list[str]) -> None:
    top = gearsym.load(arch)
    assert top.input.name != top.output.name
    assert no_eval == []


def test_bad_files_parse_without_eval(no_eval: list[str]) -> None:
    for path in sorted(BAD.glob("*.toml")):
        try:
            gearsym.load(os.fspath(path))
        except GearsymError:
            pass
    assert no_eval == []
