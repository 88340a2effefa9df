"""The fuzzy balance controller: the FCL parser and Mamdani engine of the C++ core (through its C
API, build/lib/libdany_fuzzy_c.so) and the fuzzy FMU (through fmpy and the orchestrator).

Facts from outside the code under test: the MacVicar-Whelan table and the sets as the issue
defines them, centroids worked by hand, an independent numpy Mamdani implementation
(tests/conformance/fuzzy/reference.py, itself checked against brute-force integration), and
controller sequences derived by hand from the update equations of docs/fuzzy.md."""

from __future__ import annotations

import ctypes
import re
import shutil
from collections.abc import Callable, Iterator
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Error, fmi2OK

from tests.conformance.fuzzy import reference as ref
from tests.conftest import BUILD, FMU_DIR, ROOT
from tests.cosim_helpers import run_scenario, write_scenario
from tests.fmu_fixtures import freed_instances, unzip_fmu
from tests.test_fmi_adapter import Messages, make_callbacks, status_of

LIB_PATH = BUILD / "lib" / "libdany_fuzzy_c.so"
FMU = FMU_DIR / "fuzzy.fmu"
DEFAULT_FCL = ROOT / "fmus" / "fuzzy" / "resources" / "macvicar_whelan.fcl"
TOL = 1e-9


# ---------------------------------------------------------------- the core, through its C API

class FclFailure(Exception):
    pass


class Core:
    def __init__(self) -> None:
        if not LIB_PATH.exists():
            pytest.fail(f"{LIB_PATH} is missing: run `make build` first")
        lib = ctypes.CDLL(str(LIB_PATH))
        for name in ("dany_fuzzy_parse", "dany_fuzzy_load"):
            f = getattr(lib, name)
            f.restype = ctypes.c_void_p
            f.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t]
        lib.dany_fuzzy_free.argtypes = [ctypes.c_void_p]
        lib.dany_fuzzy_input_count.argtypes = [ctypes.c_void_p]
        lib.dany_fuzzy_output_count.argtypes = [ctypes.c_void_p]
        lib.dany_fuzzy_evaluate.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p,
                                            ctypes.c_int]
        lib.dany_fuzzy_check_controller.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
        self.lib = lib

    def _make(self, function: Any, first: str, source: str) -> Engine:
        error = ctypes.create_string_buffer(1024)
        handle = function(first.encode(), source.encode(), error, len(error))
        if not handle:
            raise FclFailure(error.value.decode())
        return Engine(self.lib, handle)

    def parse(self, text: str, source: str = "test.fcl") -> Engine:
        return self._make(self.lib.dany_fuzzy_parse, text, source)

    def load(self, path: Path | str, source: str = "test.fcl") -> Engine:
        return self._make(self.lib.dany_fuzzy_load, str(path), source)


class Engine:
    def __init__(self, lib: ctypes.CDLL, handle: int) -> None:
        self.lib, self.handle = lib, ctypes.c_void_p(handle)
        self.inputs = lib.dany_fuzzy_input_count(self.handle)
        self.outputs = lib.dany_fuzzy_output_count(self.handle)

    def __del__(self) -> None:
        self.lib.dany_fuzzy_free(self.handle)

    def evaluate(self, inputs: np.ndarray, resolution: int = 0) -> np.ndarray:
        x = np.ascontiguousarray(np.atleast_2d(inputs), dtype=np.float64)
        out = np.zeros((len(x), self.outputs))
        assert self.lib.dany_fuzzy_evaluate(self.handle, len(x), x.ctypes.data, out.ctypes.data, resolution) == 0
        return out

    def controller_problem(self) -> str:
        error = ctypes.create_string_buffer(1024)
        self.lib.dany_fuzzy_check_controller(self.handle, error, len(error))
        return error.value.decode()


@pytest.fixture(scope="module")
def core() -> Core:
    return Core()


@pytest.fixture(scope="module")
def default_engine(core: Core) -> Engine:
    return core.load(DEFAULT_FCL)


def reference_du(pairs: np.ndarray, resolution: int = 0, system: ref.MamdaniSystem | None = None) -> np.ndarray:
    system = system or ref.default_system()
    return np.array([ref.infer(system, {"e": e, "de": de}, resolution) for e, de in pairs])


# ---- the default rule base

def test_default_fcl_encodes_the_mac_vicar_whelan_table(default_engine: Engine) -> None:
    """At the peaks (i/3, j/3) exactly one rule fires, fully: du is the centroid of the set
    clip(i + j): its peak k/3 inside (symmetric triangles), +-8/9 for the shoulders on [-1, 1]
    (the centroid of a right triangle on [2/3, 1] with its right angle at 1)."""
    centroids = [-8 / 9, -2 / 3, -1 / 3, 0, 1 / 3, 2 / 3, 8 / 9]
    for i in range(-3, 4):
        for j in range(-3, 4):
            du = default_engine.evaluate(np.array([i / 3, j / 3]))[0, 0]
            assert du == pytest.approx(centroids[int(np.clip(i + j, -3, 3)) + 3], abs=1e-12), (i, j)


def centroid_of_polyline(vertices: list[tuple[Fraction, Fraction]]) -> Fraction:
    area = moment = Fraction(0)
    for (u, p), (v, q) in zip(vertices, vertices[1:], strict=False):
        area += (v - u) * (p + q) / 2
        moment += (v - u) * (u * (2 * p + q) + v * (p + 2 * q)) / 6
    return moment / area


def test_hand_derived_centroids(default_engine: Engine) -> None:
    f = Fraction
    # e = 0.1: ZE 0.7 and PS 0.3; de = 0: ZE 1. Rules ZE,ZE -> ZE (0.7) and PS,ZE -> PS (0.3). The
    # max of ZE cut at 0.7 and PS cut at 0.3: up 1 + 3x to 0.7 at -0.1, flat to 0.1, down 1 - 3x to
    # 0.3 at 7/30, flat to where PS's edge 2 - 3x is 0.3 (17/30), down to 0 at 2/3.
    vertices = [(f(-1, 3), f(0)), (f(-1, 10), f(7, 10)), (f(1, 10), f(7, 10)), (f(7, 30), f(3, 10)),
                (f(17, 30), f(3, 10)), (f(2, 3), f(0))]
    assert default_engine.evaluate(np.array([0.1, 0.0]))[0, 0] == pytest.approx(float(centroid_of_polyline(vertices)),
                                                                               abs=1e-14)
    # e = 1/6 (ZE and PS 0.5), de = 0: ZE and PS cut at 0.5, a trapezoid symmetric about 1/6.
    assert default_engine.evaluate(np.array([1 / 6, 0.0]))[0, 0] == pytest.approx(1 / 6, abs=1e-14)
    # e = de = 1/6: ZE, PS, PS, PM all at 0.5: a trapezoid on [-1/3, 1] symmetric about 1/3.
    assert default_engine.evaluate(np.array([1 / 6, 1 / 6]))[0, 0] == pytest.approx(1 / 3, abs=1e-14)
    # Odd symmetry of the table and the sets: du(-e, -de) = -du(e, de).
    assert default_engine.evaluate(np.array([-0.1, 0.0]))[0, 0] == pytest.approx(-float(centroid_of_polyline(vertices)),
                                                                                abs=1e-14)


def test_the_reference_agrees_with_brute_force_integration() -> None:
    """The numpy reference's exact centroid against a fine midpoint sum (error O(h^2) per kink),
    so the comparison below is not the reference agreeing with itself."""
    system = ref.default_system()
    rng = np.random.default_rng(1)
    x = -1 + (np.arange(400_000) + 0.5) * 2 / 400_000
    sets = ref.seven_sets()
    for e, de in rng.uniform(-1.2, 1.2, size=(20, 2)):
        fired = ref.firing(system, {"e": e, "de": de})
        f = np.zeros_like(x)
        for term, w in fired:
            f = np.maximum(f, np.minimum(w, np.interp(x, *sets[term])))
        assert ref.exact_centroid(system, fired) == pytest.approx(np.sum(x * f) / np.sum(f), abs=1e-9)


def random_pairs(n: int, seed: int) -> np.ndarray:
    """Uniform on [-1.4, 1.4]^2 (about half of them saturated in e or de after clipping at 1),
    plus the grid of the edges and the saturation boundaries."""
    edges = np.array([-1.4, -1.0, -1 + 1e-9, -0.5, 0.0, 0.5, 1 - 1e-9, 1.0, 1.4])
    grid = np.array([(a, b) for a in edges for b in edges])
    return np.vstack([np.random.default_rng(seed).uniform(-1.4, 1.4, size=(n, 2)), grid])


def test_core_equals_an_independent_mamdani_over_random_pairs(default_engine: Engine) -> None:
    pairs = random_pairs(1500, seed=7)
    assert np.mean(np.any(np.abs(pairs) >= 1, axis=1)) > 0.4, "the saturated edges are well covered"
    got = default_engine.evaluate(pairs)[:, 0]
    want = reference_du(pairs)
    worst = int(np.argmax(np.abs(got - want)))
    assert abs(got[worst] - want[worst]) <= TOL, f"at (e, de) = {pairs[worst]}: {got[worst]} vs {want[worst]}"


# ---- other operators, NOT / OR / parentheses, point lists, ranges, COGS, DEFAULT

# An asymmetric system: input sets as point lists of 2-4 points, an input RANGE (clipping), an
# output universe narrower than its sets, and conditions with NOT, OR and parentheses.
ALT_INPUT_SETS = {
    "e": [("lo", [(-1.0, 1.0), (-0.2, 0.0)]), ("mid", [(-0.6, 0.0), (-0.1, 0.9), (0.3, 1.0), (0.7, 0.0)]),
          ("hi", [(0.0, 0.0), (0.5, 0.4), (0.9, 1.0)])],
    "de": [("neg", [(-0.8, 1.0), (0.1, 0.0)]), ("pos", [(-0.3, 0.0), (0.6, 1.0)])],
}
ALT_OUTPUT_SETS = [("a", [(-1.2, 0.0), (-0.7, 1.0), (-0.1, 0.0)]), ("b", [(-0.5, 0.0), (0.0, 0.8), (0.4, 0.0)]),
                   ("c", [(0.0, 0.0), (0.3, 1.0), (0.8, 1.0), (1.3, 0.0)])]
ALT_RANGE = (-0.9, 1.1)
ALT_E_RANGE = (-0.7, 0.8)
# (FCL condition, reference condition, output term)
ALT_RULES: list[tuple[str, ref.Condition, int]] = [
    ("e IS lo AND de IS neg", ("and", ("is", "e", 0), ("is", "de", 0)), 0),
    ("e IS mid OR de IS pos", ("or", ("is", "e", 1), ("is", "de", 1)), 1),
    ("NOT e IS lo AND (de IS pos OR e IS hi)",
     ("and", ("not", ("is", "e", 0)), ("or", ("is", "de", 1), ("is", "e", 2))), 2),
    ("e IS NOT mid AND de IS neg", ("and", ("not", ("is", "e", 1)), ("is", "de", 0)), 2),
    ("(e IS hi)", ("is", "e", 2), 0),
]


def points_fcl(points: list[tuple[float, float]]) -> str:
    return " ".join(f"({x!r}, {y!r})" for x, y in points)


def alt_fcl(and_op: str, or_op: str, act: str, accu: str) -> str:
    lines = ["FUNCTION_BLOCK alt", "VAR_INPUT", "  e : REAL;", "  de : REAL;", "END_VAR",
             "VAR_OUTPUT", "  du : REAL;", "END_VAR"]
    for name, sets in ALT_INPUT_SETS.items():
        lines.append(f"FUZZIFY {name}")
        lines += [f"  TERM {term} := {points_fcl(points)};" for term, points in sets]
        if name == "e":
            lines.append(f"  RANGE := ({ALT_E_RANGE[0]!r} .. {ALT_E_RANGE[1]!r});")
        lines.append("END_FUZZIFY")
    lines.append("DEFUZZIFY du")
    lines += [f"  TERM {term} := {points_fcl(points)};" for term, points in ALT_OUTPUT_SETS]
    lines += ["  METHOD : COG;", "  DEFAULT := 0.25;", f"  RANGE := ({ALT_RANGE[0]!r} .. {ALT_RANGE[1]!r});",
              "END_DEFUZZIFY", "RULEBLOCK alt",
              f"  AND : {and_op.upper()};", f"  OR : {or_op.upper()};", f"  ACT : {act.upper()};",
              f"  ACCU : {accu.upper()};"]
    names = [term for term, _ in ALT_OUTPUT_SETS]
    lines += [f"  RULE r{k} : IF {cond} THEN du IS {names[out]};" for k, (cond, _, out) in enumerate(ALT_RULES)]
    lines += ["END_RULEBLOCK", "END_FUNCTION_BLOCK"]
    return "\n".join(lines) + "\n"


def alt_system(and_op: str, or_op: str, act: str, accu: str) -> ref.MamdaniSystem:
    def sets(named: list[tuple[str, list[tuple[float, float]]]]) -> list[ref.Points]:
        return [(np.array([x for x, _ in p]), np.array([y for _, y in p])) for _, p in named]

    return ref.MamdaniSystem({name: sets(s) for name, s in ALT_INPUT_SETS.items()}, sets(ALT_OUTPUT_SETS),
                             ALT_RANGE[0], ALT_RANGE[1], [(c, out) for _, c, out in ALT_RULES],
                             and_op=and_op, or_op=or_op, act=act, accu=accu, default=0.25,
                             clip_inputs={"e": ALT_E_RANGE})


OPERATORS = [("min", "max", "min", "max"), ("prod", "asum", "prod", "bsum"), ("bdif", "bsum", "min", "bsum"),
             ("min", "asum", "prod", "max")]


@pytest.mark.parametrize("operators", OPERATORS, ids=["-".join(o) for o in OPERATORS])
def test_operators_and_conditions_match_the_reference(core: Core, operators: tuple[str, str, str, str]) -> None:
    engine = core.parse(alt_fcl(*operators))
    system = alt_system(*operators)
    pairs = random_pairs(400, seed=11)
    got = engine.evaluate(pairs)[:, 0]
    want = reference_du(pairs, system=system)
    worst = int(np.argmax(np.abs(got - want)))
    assert abs(got[worst] - want[worst]) <= TOL, f"at {pairs[worst]}: {got[worst]} vs {want[worst]}"
    # Sampled too (midpoint rule on N points).
    np.testing.assert_allclose(engine.evaluate(pairs[:50], 101)[:, 0], reference_du(pairs[:50], 101, system),
                               rtol=0, atol=1e-12)


def test_default_value_when_no_rule_fires(core: Core) -> None:
    """SMALL_FCL's rules need e or de away from 0 (N and P are 0 there): at (0, 0) none fires."""
    engine = core.parse(SMALL_FCL.replace("DEFAULT := 0;", "DEFAULT := 0.25;"))
    assert engine.evaluate(np.array([0.0, 0.0]))[0, 0] == 0.25
    assert engine.evaluate(np.array([0.0, 0.5]))[0, 0] == pytest.approx(0.5)  # rule 2 alone: P's peak


def test_cogs_is_the_weighted_mean_of_singletons(core: Core) -> None:
    text = DEFAULT_FCL.read_text()
    start, end = text.index("DEFUZZIFY du"), text.index("END_DEFUZZIFY")
    positions = [-0.9, -0.6, -0.25, 0.0, 0.3, 0.65, 1.0]
    singletons = "\n".join(f"    TERM {n} := {p};" for n, p in zip(ref.NAMES, positions, strict=True))
    engine = core.parse(text[:start] + f"DEFUZZIFY du\n{singletons}\n    METHOD : COGS;\n    DEFAULT := 0;\n"
                        + text[end:])
    system = ref.default_system()
    for e, de in random_pairs(100, seed=3):
        best = [0.0] * 7
        for term, w in ref.firing(system, {"e": e, "de": de}):
            best[term] = max(best[term], w)
        want = sum(w * p for w, p in zip(best, positions, strict=True)) / sum(best)
        assert engine.evaluate(np.array([e, de]))[0, 0] == pytest.approx(want, abs=1e-12)


# ---- sampled mode

def test_sampled_centroid_converges_to_the_exact_one(default_engine: Engine) -> None:
    pairs = random_pairs(200, seed=5)
    exact = default_engine.evaluate(pairs)[:, 0]
    errors = [float(np.max(np.abs(default_engine.evaluate(pairs, n)[:, 0] - exact))) for n in (10, 100, 1000, 10000)]
    assert all(b < a / 20 for a, b in zip(errors, errors[1:], strict=False)), errors  # O(1/N^2)
    assert errors[-1] < 1e-6
    assert errors[0] > 1e-3, "the sampled mode really samples"
    np.testing.assert_allclose(default_engine.evaluate(pairs[:100], 101)[:, 0], reference_du(pairs[:100], 101),
                               rtol=0, atol=1e-12)


# ---- FCL errors

SMALL_FCL = """\
FUNCTION_BLOCK t
VAR_INPUT
  e : REAL;
  de : REAL;
END_VAR
VAR_OUTPUT
  du : REAL;
END_VAR
FUZZIFY e
  TERM N := (-1, 1) (0, 0);
  TERM P := (0, 0) (1, 1);
END_FUZZIFY
FUZZIFY de
  TERM N := (-1, 1) (0, 0);
  TERM P := (0, 0) (1, 1);
END_FUZZIFY
DEFUZZIFY du
  TERM N := TRIAN -1 -0.5 0;
  TERM P := TRIAN 0 0.5 1;
  METHOD : COG;
  DEFAULT := 0;
  RANGE := (-1 .. 1);
END_DEFUZZIFY
RULEBLOCK r
  AND : MIN;
  RULE 1 : IF e IS N AND de IS N THEN du IS N;
  RULE 2 : IF e IS P OR de IS P THEN du IS P;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""

# (id, [(old, new) replacements, the first occurrence each], text on the error's line, message regex)
ERROR_CASES: list[tuple[str, list[tuple[str, str]], str, str]] = [
    ("unknown_keyword", [("RULEBLOCK r", "RULEBLOK r")], "RULEBLOK",
     r"expected VAR_INPUT, VAR_OUTPUT, FUZZIFY, DEFUZZIFY, RULEBLOCK or END_FUNCTION_BLOCK, got 'RULEBLOK'"),
    ("unknown_keyword_in_block", [("DEFAULT := 0;", "DEFAULTS := 0;")], "DEFAULTS",
     r"expected TERM, METHOD, DEFAULT, RANGE or END_DEFUZZIFY in DEFUZZIFY 'du' \(line 17\), got 'DEFAULTS'"),
    ("unsupported_method", [("METHOD : COG;", "METHOD : MOM;")], "MOM",
     r"expected COG, COGS after METHOD :, got 'MOM'"),
    ("unsupported_operator", [("AND : MIN;", "AND : HAMACHER;")], "HAMACHER",
     r"expected MIN, PROD, BDIF after AND :, got 'HAMACHER'"),
    ("unsupported_type", [("  e : REAL;", "  e : INT;")], "INT", r"expected REAL \(the only supported type\)"),
    ("missing_end_fuzzify", [("END_FUZZIFY\nFUZZIFY de", "FUZZIFY de")], "FUZZIFY de",
     r"expected TERM, RANGE or END_FUZZIFY in FUZZIFY 'e' \(line 9\), got 'FUZZIFY'"),
    ("missing_end_ruleblock", [("END_RULEBLOCK\n", "")], "END_FUNCTION_BLOCK",
     r"expected AND, OR, ACT, ACCU, RULE or END_RULEBLOCK in RULEBLOCK \(line 24\), got 'END_FUNCTION_BLOCK'"),
    ("missing_end_function_block", [("END_FUNCTION_BLOCK\n", "")], "END_RULEBLOCK",
     r"expected VAR_INPUT, .* or END_FUNCTION_BLOCK, got end of file"),
    ("missing_end_var", [("  de : REAL;\nEND_VAR", "  de : REAL;")], "VAR_OUTPUT",
     r"expected a variable name or END_VAR in VAR_INPUT, got 'VAR_OUTPUT'"),
    ("term_missing_semicolon", [("TRIAN 0 0.5 1;", "TRIAN 0 0.5 1")], "METHOD",
     r"expected ';' after TERM, got 'METHOD'"),
    ("term_point_syntax", [("TERM N := (-1, 1) (0, 0);", "TERM N := (-1 1) (0, 0);")], "TERM N := (-1 1)",
     r"expected ',' between the point's x and membership degree, got '1'"),
    ("term_trian_order", [("TRIAN -1 -0.5 0;", "TRIAN -1 0.5 0;")], "TRIAN -1 0.5 0",
     r"TERM 'N' of 'du': TRIAN needs a < b < c, got -1 0.5 0"),
    ("term_points_not_increasing", [("TERM P := (0, 0) (1, 1);", "TERM P := (0, 0) (-0.5, 1);")], "(-0.5, 1)",
     r"TERM 'P' of 'e': the points' x must increase, but -0.5 follows 0"),
    ("term_degree_out_of_range", [("TERM P := (0, 0) (1, 1);", "TERM P := (0, 0) (1, 1.5);")], "(1, 1.5)",
     r"membership degree 1.5 is outside \[0, 1\]"),
    ("term_single_point", [("TERM P := (0, 0) (1, 1);", "TERM P := (0, 0);")], "TERM P := (0, 0);",
     r"a point list needs at least 2 points"),
    ("term_duplicate", [("TERM P := (0, 0) (1, 1);", "TERM N := (0, 0) (1, 1);")], "TERM N := (0, 0) (1, 1)",
     r"TERM 'N' of 'e' is already defined \(line 10\)"),
    ("term_keyword_as_name", [("TERM N := (-1, 1)", "TERM AND := (-1, 1)")], "TERM AND",
     r"expected a term name after TERM, got the keyword 'AND'"),
    ("singleton_needs_cogs", [("TERM P := TRIAN 0 0.5 1;", "TERM P := 0.5;")], "TERM P := 0.5;",
     r"TERM 'P' of 'du' is a singleton: singletons need METHOD : COGS"),
    ("cogs_needs_singletons", [("METHOD : COG;", "METHOD : COGS;")], "METHOD",
     r"METHOD : COGS needs singleton TERMs, but TERM 'N' of 'du' \(line 18\) is a membership function"),
    ("rule_undefined_variable", [("OR de IS P", "OR x IS P")], "RULE 2", r"rule 2: undefined input variable 'x'"),
    ("rule_output_in_condition", [("OR de IS P", "OR du IS P")], "RULE 2",
     r"rule 2: undefined input variable 'du' \(it is a VAR_OUTPUT\)"),
    ("rule_undefined_term", [("de IS N THEN", "de IS Z THEN")], "RULE 1",
     r"rule 1: 'de' has no term 'Z' \(its terms: N, P\)"),
    ("rule_undefined_output", [("THEN du IS P", "THEN u IS P")], "RULE 2", r"rule 2: undefined output variable 'u'"),
    ("rule_undefined_output_term", [("THEN du IS P", "THEN du IS Q")], "RULE 2", r"rule 2: 'du' has no term 'Q'"),
    ("rule_missing_then", [("de IS N THEN", "de IS N")], "RULE 1",
     r"expected THEN after the rule's condition, got 'du'"),
    ("rule_unclosed_parenthesis", [("IF e IS P OR de IS P", "IF (e IS P OR de IS P")], "RULE 2",
     r"expected '\)' to close the parenthesis, got 'THEN'"),
    ("range_min_above_max", [("RANGE := (-1 .. 1);", "RANGE := (1 .. -1);")], "RANGE",
     r"RANGE min 1 must be < max -1"),
    ("range_empty", [("RANGE := (-1 .. 1);", "RANGE := (0.5 .. 0.5);")], "RANGE", r"RANGE min 0.5 must be < max 0.5"),
    ("fuzzify_undeclared", [("FUZZIFY de", "FUZZIFY d")], "FUZZIFY d",
     r"FUZZIFY 'd': 'd' is not declared in a VAR_INPUT block"),
    ("input_without_fuzzify", [("  de : REAL;", "  de : REAL;\n  x : REAL;")], "x : REAL",
     r"VAR_INPUT 'x' has no FUZZIFY block"),
    ("output_without_defuzzify", [("  du : REAL;", "  du : REAL;\n  y : REAL;")], "y : REAL",
     r"VAR_OUTPUT 'y' has no DEFUZZIFY block"),
    ("no_rules", [("  RULE 1 : IF e IS N AND de IS N THEN du IS N;\n", ""),
                  ("  RULE 2 : IF e IS P OR de IS P THEN du IS P;\n", "")], "RULEBLOCK", r"RULEBLOCK defines no RULE"),
    ("text_after_the_end", [("END_FUNCTION_BLOCK", "END_FUNCTION_BLOCK\nEXTRA")], "EXTRA",
     r"expected end of file after END_FUNCTION_BLOCK, got 'EXTRA'"),
    ("unexpected_character", [("AND : MIN;", "AND : MIN; @")], "AND : MIN; @", r"unexpected character '@'"),
    ("unterminated_comment", [("RULEBLOCK r", "RULEBLOCK r (* unfinished")], "RULEBLOCK",
     r"unterminated comment \(\*"),
    ("invalid_number", [("DEFAULT := 0;", "DEFAULT := 0x1;")], "DEFAULT", r"invalid number '0x\.\.\.'"),
]


def mutate(text: str, replacements: list[tuple[str, str]]) -> str:
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def test_the_small_fcl_of_the_error_cases_is_valid(core: Core) -> None:
    engine = core.parse(SMALL_FCL)
    assert engine.evaluate(np.array([-1.0, -1.0]))[0, 0] == pytest.approx(-0.5)


@pytest.mark.parametrize("case", ERROR_CASES, ids=[c[0] for c in ERROR_CASES])
def test_bad_fcl_is_reported_with_its_line(core: Core, case: tuple[str, list[tuple[str, str]], str, str]) -> None:
    _, replacements, line_text, message = case
    text = mutate(SMALL_FCL, replacements)
    line = next(k + 1 for k, content in enumerate(text.splitlines()) if line_text in content)
    with pytest.raises(FclFailure) as failure:
        core.parse(text, "bad.fcl")
    assert re.fullmatch(rf"bad\.fcl:{line}: .*{message}.*", str(failure.value)), str(failure.value)


def test_the_brief_example_message(core: Core) -> None:
    text = DEFAULT_FCL.read_text().replace("TERM PB := (0.6666666666666666, 0) (1, 1);\nEND_FUZZIFY",
                                          "TERM PB := (0.6666666666666666, 0) (1, 1)\nEND_FUZZIFY", 1)
    line = text.splitlines().index("END_FUZZIFY") + 1
    with pytest.raises(FclFailure, match=rf"^mamdani\.fcl:{line}: expected ';' after TERM, got 'END_FUZZIFY'$"):
        core.parse(text, "mamdani.fcl")


def test_missing_file(core: Core, tmp_path: Path) -> None:
    with pytest.raises(FclFailure, match=r"^nope\.fcl: cannot open '.*nope\.fcl'$"):
        core.load(tmp_path / "nope.fcl", "nope.fcl")


def test_controller_variables_are_checked(core: Core) -> None:
    assert core.parse(SMALL_FCL).controller_problem() == ""
    renamed = SMALL_FCL.replace("de", "rate")
    problem = core.parse(renamed, "renamed.fcl").controller_problem()
    assert problem.startswith("renamed.fcl:1: the controller needs VAR_INPUT e and de and VAR_OUTPUT du")
    assert "declares VAR_INPUT 'e', 'rate' and VAR_OUTPUT 'du'" in problem


# ---------------------------------------------------------------- the FMU

class FuzzySlave:
    """An FMU2Slave of the fuzzy FMU with a recording logger and variables by name."""

    def __init__(self, unzipped: str, description: Any) -> None:
        self.variables = {v.name: v for v in description.modelVariables}
        self.messages = Messages()
        self.callbacks = make_callbacks(self.messages)
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, modelIdentifier="fuzzy",
                             instanceName="fuzzy")
        self.fmu.instantiate(callbacks=self.callbacks)
        self.time = 0.0

    def set(self, **values: Any) -> None:
        for name, value in values.items():
            v = self.variables[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
                      "String": self.fmu.setString}[v.type]
            setter([v.valueReference], [value])

    def start(self, params: dict[str, Any] | None = None, zmp_ref: float = 0.0, zmp: float = 0.0) -> int:
        """fmi2ExitInitializationMode's status."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**(params or {}), zmp_ref=zmp_ref, zmp=zmp)
        return status_of(self.fmu.exitInitializationMode)

    def outputs(self) -> dict[str, float]:
        names = ("M", "e", "de", "dU", "zmp_filtered")
        values = self.fmu.getReal([self.variables[n].valueReference for n in names])
        return dict(zip(names, values, strict=True))

    def step(self, zmp_ref: float, zmp: float, h: float = 0.02) -> dict[str, float]:
        self.set(zmp_ref=zmp_ref, zmp=zmp)
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h
        return self.outputs()

    def run(self, zmp_ref: list[float], zmp: list[float]) -> dict[str, np.ndarray]:
        """Steps 1.. of the sequences (index 0 was the start's input)."""
        rows = [self.outputs()] + [self.step(r, z) for r, z in zip(zmp_ref[1:], zmp[1:], strict=True)]
        return {name: np.array([row[name] for row in rows]) for name in rows[0]}


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory: pytest.TempPathFactory) -> str:
    return unzip_fmu(FMU, tmp_path_factory)


@pytest.fixture(scope="module")
def description(unzipped: str) -> Any:
    return read_model_description(unzipped)


@pytest.fixture
def new_slave(unzipped: str, description: Any) -> Iterator[Callable[[], FuzzySlave]]:
    yield from freed_instances(lambda: FuzzySlave(unzipped, description))


def test_fmu_interface(description: Any) -> None:
    """The names, units and defaults the scenarios and docs/fuzzy.md rely on; M and the
    monitoring outputs have no direct feedthrough (no algebraic loop through the gait)."""
    v = {x.name: x for x in description.modelVariables}
    assert {n for n, x in v.items() if x.causality == "input"} == {"zmp_ref", "zmp"}
    assert {n for n, x in v.items() if x.causality == "output"} == {"M", "e", "de", "dU", "zmp_filtered"}
    assert v["M"].unit == "rad" and v["dU"].unit == "rad" and v["zmp"].unit == "m" and v["e"].unit == "m"
    assert v["zmp_filtered"].unit == "m" and v["zmp_filter"].unit == "s" and v["zmp_filter"].start == "0"
    for name, value in ref.DEFAULTS.items():
        start = v[name].start
        assert float(start == "true" if v[name].type == "Boolean" else start) == value, name
    assert v["fcl_file"].type == "String" and v["fcl_file"].start == "macvicar_whelan.fcl"
    for output in description.outputs:
        assert output.dependencies == [], output.variable.name
    assert description.coSimulation.canGetAndSetFMUstate


def test_fmu_sequence_equals_the_independent_controller(new_slave: Callable[[], FuzzySlave]) -> None:
    """1,200 controller steps with random references and ZMPs (scaled e and de often beyond +-1),
    through the FMU, against the numpy controller; M reaches both clamps."""
    rng = np.random.default_rng(42)
    n = 1201
    zmp_ref = rng.choice([-0.06, 0.0, 0.06], size=n) * (rng.uniform(size=n) < 0.9)
    zmp = rng.uniform(-0.09, 0.09, size=n)
    # Drift phases that drive M into each clamp.
    zmp[200:300], zmp_ref[200:300] = -0.05, 0.06
    zmp[500:600], zmp_ref[500:600] = 0.05, -0.06
    params = {"Gde": 20.0}  # |de| >= 5 cm saturates
    slave = new_slave()
    assert slave.start(params, zmp_ref=zmp_ref[0], zmp=zmp[0]) == fmi2OK
    got = slave.run(list(zmp_ref), list(zmp))
    want = ref.simulate_pd(zmp_ref, zmp, params)
    for name in ("e", "de", "dU", "M"):
        np.testing.assert_allclose(got[name], want[name], rtol=0, atol=TOL, err_msg=name)
    assert np.mean(np.abs(want["e_n"]) >= 1) > 0.3 and np.mean(np.abs(want["de_n"]) >= 1) > 0.05
    assert got["M"].min() == ref.DEFAULTS["M_min"] and got["M"].max() == ref.DEFAULTS["M_max"]


HAND_GAINS = {"Ge": 20.0, "Gde": 20.0, "Gdu": -0.03}


def test_incremental_pd_hand_sequence(new_slave: Callable[[], FuzzySlave]) -> None:
    """With Ge = Gde = 20 /m, errors of multiples of 1/60 m put e_n and de_n on the sets' peaks,
    where one rule fires fully and du is the consequent's centroid (k/3, or +-8/9 at the ends):
      step  e [m]   de [m]   e_n   de_n   rule        du     dU = -0.03 du   M
      1     1/60    1/60     1/3   1/3    PS+PS=PM    2/3    -0.02          -0.02
      2     1/60    0        1/3   0      PS+ZE=PS    1/3    -0.01          -0.03
      3     0      -1/60     0    -1/3    ZE+NS=NS   -1/3    +0.01          -0.02
      4    -1/30   -1/30    -2/3  -2/3    NM+NM->NB  -8/9    +0.02667       0.00667
      5     0.1     0.1333   1     1      PB+PB=PB    8/9    -0.02667      -0.02   (e_n, de_n clipped)
      6     0.1     0        1     0      PB+ZE=PB    8/9    -0.02667      -0.04667"""
    slave = new_slave()
    assert slave.start(HAND_GAINS) == fmi2OK
    assert slave.outputs() == {"M": 0.0, "e": 0.0, "de": 0.0, "dU": 0.0, "zmp_filtered": 0.0}
    rows = [slave.step(zmp_ref=e, zmp=0.0) for e in (1 / 60, 1 / 60, 0.0, -1 / 30, 0.1, 0.1)]
    expected = [(1 / 60, 1 / 60, -0.02, -0.02), (1 / 60, 0.0, -0.01, -0.03), (0.0, -1 / 60, 0.01, -0.02),
                (-1 / 30, -1 / 30, 0.08 / 3, -0.02 + 0.08 / 3), (0.1, 0.1 + 1 / 30, -0.08 / 3, -0.02),
                (0.1, 0.0, -0.08 / 3, -0.02 - 0.08 / 3)]
    for k, (row, (e, de, du, m)) in enumerate(zip(rows, expected, strict=True), start=1):
        assert row["e"] == pytest.approx(e, abs=1e-15), k
        assert row["de"] == pytest.approx(de, abs=1e-15), k
        assert row["dU"] == pytest.approx(du, abs=1e-12), k
        assert row["M"] == pytest.approx(m, abs=1e-12), k
    # The error is zmp_ref - zmp: the same error from the ZMP side gives the same step.
    other = new_slave()
    assert other.start(HAND_GAINS, zmp_ref=0.02, zmp=0.02) == fmi2OK
    assert other.step(zmp_ref=0.02, zmp=0.02 - 1 / 60)["M"] == pytest.approx(-0.02, abs=1e-12)


def test_clamp_and_anti_windup_hand_sequence(new_slave: Callable[[], FuzzySlave]) -> None:
    """Gde = 0 (de_n = 0, ZE) and Ge = 20 /m: e = 1/60 m gives PS+ZE = PS, du = 1/3, dU = Gdu/3.
    With Gdu = 0.03 rad and M in [-0.035, 0.035]: M = 0.01, 0.02, 0.03, then 0.035 (the clamp takes
    half the increment) and 0.035 for ten more steps while dU stays 0.01. A reversed error
    (e = -1/60 m, dU = -0.01) leaves the clamp at the very next step, M = 0.025, as the stored state
    is the clamped M; an integrator that kept the dropped increments (0.01 * 14 = 0.14) would
    need 11 steps to get back below 0.035. Then the same at the lower limit."""
    slave = new_slave()
    assert slave.start({"Ge": 20.0, "Gde": 0.0, "Gdu": 0.03, "M_min": -0.035, "M_max": 0.035}) == fmi2OK
    up = [slave.step(1 / 60, 0.0) for _ in range(14)]
    assert [r["M"] for r in up] == pytest.approx([0.01, 0.02, 0.03] + [0.035] * 11, abs=1e-12)
    assert [r["dU"] for r in up] == pytest.approx([0.01] * 14, abs=1e-12)
    down = [slave.step(-1 / 60, 0.0) for _ in range(10)]
    assert [r["M"] for r in down] == pytest.approx([0.025, 0.015, 0.005, -0.005, -0.015, -0.025] + [-0.035] * 4,
                                                   abs=1e-12)
    assert slave.step(1 / 60, 0.0)["M"] == pytest.approx(-0.025, abs=1e-12)


def test_disabled_controller_keeps_M0(new_slave: Callable[[], FuzzySlave]) -> None:
    slave = new_slave()
    assert slave.start({"enabled": False, "M0": 0.1}, zmp_ref=0.06) == fmi2OK
    rows = [slave.step(0.06, z) for z in (0.0, 0.03, -0.02)]
    assert [r["M"] for r in rows] == [0.1, 0.1, 0.1]
    assert [r["dU"] for r in rows] == [0.0, 0.0, 0.0]
    assert [r["e"] for r in rows] == pytest.approx([0.06, 0.03, 0.08])
    assert [r["de"] for r in rows] == pytest.approx([0.0, -0.03, 0.05])


def test_zmp_filter_low_passes_the_measured_zmp_only(new_slave: Callable[[], FuzzySlave]) -> None:
    """zmp_filter = tau: the measured ZMP through y += (1 - exp(-h/tau)) (z - y) at each sample,
    started at the ZMP of initialisation; the reference is not filtered. Hand-derived: the ZMP
    steps from 0 to 0.03 m and stays, so after k samples of h the filtered ZMP is
    0.03 (1 - exp(-k h / tau)), and e = zmp_ref - that; de is the change of e. Uneven steps (h =
    0.02 then 0.01 s) follow exp(-sum h / tau); zmp_filtered reports the filtered ZMP. With the
    controller disabled M stays M0."""
    tau, z = 0.2, 0.03
    slave = new_slave()
    assert slave.start({"zmp_filter": tau, "enabled": False}, zmp_ref=0.01, zmp=0.0) == fmi2OK
    steps = [0.02, 0.02, 0.02, 0.01, 0.01, 0.04]
    rows = [slave.step(zmp_ref=0.01, zmp=z, h=h) for h in steps]
    elapsed = np.cumsum(steps)
    e = 0.01 - z * (1 - np.exp(-elapsed / tau))
    assert [r["e"] for r in rows] == pytest.approx(list(e), abs=1e-15)
    assert [r["zmp_filtered"] for r in rows] == pytest.approx(list(0.01 - e), abs=1e-15)
    assert [r["de"] for r in rows] == pytest.approx(list(np.diff(np.concatenate([[0.01], e]))), abs=1e-15)
    # A step of the reference reaches e at once: only the measurement is filtered.
    assert slave.step(zmp_ref=0.05, zmp=z, h=0.02)["e"] == pytest.approx(
        0.05 - z * (1 - np.exp(-(elapsed[-1] + 0.02) / tau)), abs=1e-15)
    # zmp_filter = 0 (the default): the raw sample.
    raw = new_slave()
    assert raw.start({"enabled": False}, zmp_ref=0.01, zmp=0.0) == fmi2OK
    raw_row = raw.step(zmp_ref=0.01, zmp=z)
    assert raw_row["e"] == pytest.approx(0.01 - z, abs=1e-15) and raw_row["zmp_filtered"] == z


def test_fmu_sampled_defuzzification(new_slave: Callable[[], FuzzySlave]) -> None:
    rng = np.random.default_rng(8)
    zmp_ref, zmp = np.zeros(41), rng.uniform(-0.06, 0.06, size=41)
    params = {"defuzz_resolution": 51}
    slave = new_slave()
    assert slave.start(params, zmp_ref=zmp_ref[0], zmp=zmp[0]) == fmi2OK
    got = slave.run(list(zmp_ref), list(zmp))
    want, exact = ref.simulate_pd(zmp_ref, zmp, params), ref.simulate_pd(zmp_ref, zmp)
    np.testing.assert_allclose(got["dU"], want["dU"], rtol=0, atol=1e-12)
    assert np.max(np.abs(got["dU"] - exact["dU"])) > 1e-6, "the resolution reaches the engine"


def bad_fcl(tmp_path: Path, name: str = "bad.fcl") -> tuple[Path, int]:
    text = DEFAULT_FCL.read_text().replace("TERM PS := TRIAN 0 0.3333333333333333 0.6666666666666666;",
                                          "TERM PS := TRIAN 0 0.3333333333333333 0.6666666666666666", 1)
    path = tmp_path / name
    path.write_text(text)
    line = next(k + 1 for k, content in enumerate(text.splitlines()) if "TERM PM" in content)
    return path, line


def test_fmu_reports_bad_fcl_with_its_line(new_slave: Callable[[], FuzzySlave], tmp_path: Path) -> None:
    path, line = bad_fcl(tmp_path)
    slave = new_slave()
    assert slave.start({"fcl_file": str(path)}) == fmi2Error
    assert f"{path}:{line}: expected ';' after TERM, got 'TERM'" in slave.messages.errors()


def test_fmu_missing_fcl_file_names_where_it_looked(new_slave: Callable[[], FuzzySlave], unzipped: str,
                                                   tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    slave = new_slave()
    assert slave.start({"fcl_file": "nope.fcl"}) == fmi2Error
    message = slave.messages.errors()[0]
    assert message.startswith("nope.fcl: file not found (looked for ")
    assert str(Path(unzipped) / "resources" / "nope.fcl") in message and str(tmp_path / "nope.fcl") in message


def always_pb(text: str) -> str:
    """The default rule base with every consequent PB: du = 8/9 wherever a rule fires."""
    return re.sub(r"THEN du IS \w+;", "THEN du IS PB;", text)


def test_fcl_file_lookup_order(new_slave: Callable[[], FuzzySlave], tmp_path: Path,
                               monkeypatch: pytest.MonkeyPatch) -> None:
    """Relative names: resources/ first, then the working directory; "./name" the working
    directory only; an absolute path as it is (docs/fuzzy.md)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "macvicar_whelan.fcl").write_text(always_pb(DEFAULT_FCL.read_text()))
    shutil.copy(tmp_path / "macvicar_whelan.fcl", tmp_path / "tuned.fcl")
    gains = {"Ge": 20.0, "Gde": 0.0, "Gdu": 0.03}
    cases = {"macvicar_whelan.fcl": 0.01, "./macvicar_whelan.fcl": 0.08 / 3, "tuned.fcl": 0.08 / 3,
             str(tmp_path / "tuned.fcl"): 0.08 / 3}
    for fcl_file, dU in cases.items():
        slave = new_slave()
        assert slave.start({**gains, "fcl_file": fcl_file}) == fmi2OK, slave.messages.text()
        assert slave.step(1 / 60, 0.0)["dU"] == pytest.approx(dU, abs=1e-12), fcl_file


INFEASIBLE = [
    ({"Ge": -1.0}, "infeasible parameter Ge = -1 1/m: must be finite and >= 0"),
    ({"Gde": -0.5}, "infeasible parameter Gde = -0.5 1/m: must be finite and >= 0"),
    ({"M_min": 0.2, "M_max": 0.2}, "infeasible parameters M_min = 0.2 rad, M_max = 0.2 rad: both must be finite and"
                                   " M_min < M_max"),
    ({"M0": 0.5}, "infeasible parameter M0 = 0.5 rad: must be within [M_min, M_max] = [-0.4, 0.4] rad"),
    ({"defuzz_resolution": -3}, "infeasible parameter defuzz_resolution = -3: must be >= 0"),
    ({"fcl_file": ""}, "fcl_file: is empty"),
    ({"zmp_filter": -0.1}, "infeasible parameter zmp_filter = -0.1 s: must be finite and >= 0"),
]


@pytest.mark.parametrize(("params", "message"), INFEASIBLE,
                         ids=[f"{next(iter(p))}={next(iter(p.values()))}" for p, _ in INFEASIBLE])
def test_infeasible_parameters_are_errors(new_slave: Callable[[], FuzzySlave], params: dict[str, Any],
                                          message: str) -> None:
    slave = new_slave()
    assert slave.start(params) == fmi2Error
    assert any(m.startswith(message) for m in slave.messages.errors()), slave.messages.errors()


def test_fmu_rejects_an_fcl_without_the_controller_variables(new_slave: Callable[[], FuzzySlave],
                                                            tmp_path: Path) -> None:
    path = tmp_path / "renamed.fcl"
    path.write_text(SMALL_FCL.replace("de", "rate"))
    slave = new_slave()
    assert slave.start({"fcl_file": str(path)}) == fmi2Error
    assert any(m.startswith(f"{path}:1: the controller needs VAR_INPUT e and de") for m in slave.messages.errors())


def test_fmu_runs_at_its_own_sample_time_in_the_orchestrator(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    """Decimation 20 on a 1 ms base step: M changes every 20 ms only, by one controller sample of
    the held inputs (zmp_ref steps to 0.03 m at t = 0.05 s), as the numpy controller predicts."""
    (tmp_path / "ref.csv").write_text("time,fuzzy.zmp_ref\n0,0\n0.05,0\n0.05,0.03\n1,0.03\n")
    scenario = write_scenario(tmp_path, f"""
        [simulation]
        stop = 0.2
        step = 0.001

        [fmus.fuzzy]
        path = "{FMU.as_posix()}"
        decimation = 20

        [[inputs]]
        to = "fuzzy.zmp"
        value = 0.0

        [[inputs]]
        csv = "ref.csv"

        [record]
        signals = ["fuzzy.M", "fuzzy.e"]
        """)
    run = run_scenario(scenario, capsys=capsys)
    assert run.code == 0, run.stdout + run.stderr
    result = run.result()
    t, m = np.array(result.time), np.array(result["fuzzy.M"])
    # The tables reach an FMU at the end of its step (Gauss-Seidel): the step from 0.04 to 0.06
    # sees 0.03, so samples 3.. (t = 0.06, 0.08, ...) have e = 0.03.
    samples = np.arange(11)
    zmp_ref = np.where(samples * 0.02 > 0.05, 0.03, 0.0)
    want = ref.simulate_pd(zmp_ref, np.zeros(11))["M"]
    for k in samples:
        held = (t >= 0.02 * k - 1e-9) & (t < 0.02 * (k + 1) - 1e-9)
        np.testing.assert_allclose(m[held], want[k], rtol=0, atol=TOL, err_msg=f"sample {k}")
    assert want[2] == 0.0 and want[3] < 0
