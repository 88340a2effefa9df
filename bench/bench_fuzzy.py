"""One fuzzy evaluation of the default rule base (MacVicar-Whelan, 7x7 sets, Mamdani min/min/max,
centroid): the native core (build/bench/bench_fuzzy, target <= 2 us) next to scikit-fuzzy
evaluating the same rule base in the same run, as ratios:
- fuzzy_vs_skfuzzy: its control API as a user runs it (ControlSystemSimulation.compute(), its
  default result cache on, every input distinct); most of its time goes to its rule graph
  (networkx), rebuilt at every call;
- fuzzy_vs_skfuzzy_primitives: the same inference written with its vectorised primitives
  (interp_membership, fmin/fmax on the universe, defuzz(..., "centroid")), its fastest use.
scikit-fuzzy samples the output universe (here 601 points, which contain every breakpoint k/3 of
the sets), so its centroid is within O(h^2) of the native exact one; the largest difference is
printed to show that all evaluate the same rule base. Timings are reported, never asserted."""

from __future__ import annotations

import ctypes
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
NATIVE = ROOT / "build" / "bench" / "bench_fuzzy"
LIB = ROOT / "build" / "lib" / "libdany_fuzzy_c.so"
FCL = ROOT / "fmus" / "fuzzy" / "resources" / "macvicar_whelan.fcl"
NAMES = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")
UNIVERSE_POINTS = 601
CALLS, REPEATS = 25, 3  # scikit-fuzzy's control API takes ~20 ms a call


def native_ns() -> float:
    run = subprocess.run([str(NATIVE), str(FCL)], capture_output=True, text=True, cwd=ROOT, check=True)
    sys.stdout.write(run.stdout)
    for line in run.stdout.splitlines():
        fields = dict(f.split("=", 1) for f in line.split()[1:] if "=" in f)
        if line.startswith("BENCH ") and fields.get("name") == "fuzzy_eval":
            return float(fields["ns_per_call"])
    raise RuntimeError("bench_fuzzy printed no fuzzy_eval line")


def native_values(pairs: np.ndarray) -> np.ndarray:
    lib = ctypes.CDLL(str(LIB))
    lib.dany_fuzzy_load.restype = ctypes.c_void_p
    lib.dany_fuzzy_load.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.dany_fuzzy_evaluate.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p,
                                        ctypes.c_int]
    lib.dany_fuzzy_free.argtypes = [ctypes.c_void_p]
    handle = lib.dany_fuzzy_load(str(FCL).encode(), b"bench", None, 0)
    x = np.ascontiguousarray(pairs)
    out = np.zeros(len(x))
    lib.dany_fuzzy_evaluate(handle, len(x), x.ctypes.data, out.ctypes.data, 0)
    lib.dany_fuzzy_free(handle)
    return out


def skfuzzy_simulation():  # noqa: ANN201 (skfuzzy has no type hints)
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    universe = np.linspace(-1, 1, UNIVERSE_POINTS)
    third = 1 / 3

    def add_sets(variable) -> None:  # noqa: ANN001
        variable["NB"] = np.interp(universe, [-1, -2 * third], [1, 0])
        for k, name in enumerate(NAMES[1:-1], start=1):
            c = (k - 3) * third
            variable[name] = fuzz.trimf(universe, [c - third, c, c + third])
        variable["PB"] = np.interp(universe, [2 * third, 1], [0, 1])

    e, de = ctrl.Antecedent(universe, "e"), ctrl.Antecedent(universe, "de")
    du = ctrl.Consequent(universe, "du", defuzzify_method="centroid")
    for v in (e, de, du):
        add_sets(v)
    rules = [ctrl.Rule(e[NAMES[i]] & de[NAMES[j]], du[NAMES[int(np.clip(i + j - 6, -3, 3)) + 3]])
             for i in range(7) for j in range(7)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def skfuzzy_primitives():  # noqa: ANN201
    """The same Mamdani inference from scikit-fuzzy's primitives: a function (e, de) -> du."""
    import skfuzzy as fuzz

    universe = np.linspace(-1, 1, UNIVERSE_POINTS)
    third = 1 / 3
    sets = [np.interp(universe, [-1, -2 * third], [1, 0])]
    sets += [fuzz.trimf(universe, [(k - 3) * third - third, (k - 3) * third, (k - 3) * third + third])
             for k in range(1, 6)]
    sets.append(np.interp(universe, [2 * third, 1], [0, 1]))
    table = [[int(np.clip(i + j - 6, -3, 3)) + 3 for j in range(7)] for i in range(7)]

    def evaluate(e: float, de: float) -> float:
        mu_e = [fuzz.interp_membership(universe, s, e) for s in sets]
        mu_de = [fuzz.interp_membership(universe, s, de) for s in sets]
        level = np.zeros(7)
        for i in range(7):
            for j in range(7):
                level[table[i][j]] = max(level[table[i][j]], min(mu_e[i], mu_de[j]))
        aggregated = np.zeros_like(universe)
        for k in range(7):
            if level[k] > 0:
                aggregated = np.fmax(aggregated, np.fmin(level[k], sets[k]))
        return float(fuzz.defuzz(universe, aggregated, "centroid"))

    return evaluate


def best_ns(evaluate, pairs: np.ndarray) -> tuple[float, np.ndarray]:  # noqa: ANN001
    """The fastest repeat's ns per call; pairs holds distinct inputs for each repeat (so no
    result cache can answer), values their results."""
    best, values = float("inf"), np.zeros(pairs.shape[:2])
    for r, repeat in enumerate(pairs):
        began = time.perf_counter()
        for k, (e, de) in enumerate(repeat):
            values[r, k] = evaluate(e, de)
        best = min(best, (time.perf_counter() - began) / len(repeat) * 1e9)
    return best, values


def report(name: str, what: str, ns: float, native: float, difference: float) -> None:
    ratio = ns / native
    print(f"{name:<28} {ns:11.0f} ns/call  {what}: {ratio:.0f}x the native {native:.0f} ns;"
          f" max |difference| = {difference:.1e}")
    print(f"BENCH name={name} ratio={ratio:.1f} other_ns_per_call={ns:.0f} native_ns_per_call={native:.1f}"
          f" max_difference={difference:.2e}")


def main() -> int:
    try:
        sim = skfuzzy_simulation()
        primitives = skfuzzy_primitives()
    except ImportError as e:
        print(f"scikit-fuzzy is not installed ({e}): pip install -e '.[dev]'")
        return 1
    native = native_ns()
    pairs = np.random.default_rng(0).uniform(-1, 1, size=(REPEATS, CALLS, 2))
    exact = native_values(pairs.reshape(-1, 2)).reshape(REPEATS, CALLS)

    def control_api(e: float, de: float) -> float:
        sim.input["e"], sim.input["de"] = e, de
        sim.compute()
        return float(sim.output["du"])

    ns, values = best_ns(control_api, pairs)
    report("fuzzy_vs_skfuzzy", f"scikit-fuzzy ControlSystemSimulation.compute(), {UNIVERSE_POINTS}-point universe",
           ns, native, float(np.max(np.abs(values - exact))))
    ns, values = best_ns(primitives, pairs)
    report("fuzzy_vs_skfuzzy_primitives", "scikit-fuzzy primitives (interp_membership, fmin/fmax, defuzz)",
           ns, native, float(np.max(np.abs(values - exact))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
