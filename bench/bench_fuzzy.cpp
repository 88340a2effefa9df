// Timing of the fuzzy core: one Mamdani evaluation of the default MacVicar-Whelan rule base (49
// rules, exact centroid), the same with the centroid sampled on 1001 points, and one incremental
// PD sample (scaling, the evaluation, the clamp); and the heap allocations of the evaluations
// (counted by replacing the global operator new: the hot path must make none). bench/bench_fuzzy.py
// runs this next to scikit-fuzzy. Reports only; it asserts nothing (timings depend on the machine).
#include "bench_timing.hpp"
#include "dany/fcl.hpp"
#include "dany/fuzzy_engine.hpp"
#include "dany/fuzzy_pd.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <string>
#include <vector>

namespace {
long g_allocations = 0;
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace dany::bench;
namespace f = dany::fuzzy;

int main(int argc, char** argv) {
  const std::string path = argc > 1 ? argv[1] : "fmus/fuzzy/resources/macvicar_whelan.fcl";
  f::FuzzySystem system;
  try {
    system = f::load_fcl(path, path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  f::Engine engine(system);
  // Scaled inputs over the whole square, including the saturated edges.
  std::vector<double> inputs(2 * kSamples);
  for (int i = 0; i < kSamples; ++i) {
    inputs[2 * i] = -1.2 + 2.4 * ((i * 37) % kSamples) / (kSamples - 1);
    inputs[2 * i + 1] = -1.2 + 2.4 * ((i * 101) % kSamples) / (kSamples - 1);
  }
  std::printf("fuzzy bench: best of %d repeats, %d distinct (e, de) pairs in [-1.2, 1.2]^2, rule base %s\n",
              kRepeats, kSamples, path.c_str());
  report("fuzzy_eval", "Engine::evaluate(): fuzzify, 49 rules, exact centroid", time_ns([&](int i) {
           double du = 0;
           engine.evaluate(&inputs[2 * static_cast<std::size_t>(i)], &du, 0);
           return du;
         }),
         2000);
  report("fuzzy_eval_sampled_1001", "Engine::evaluate() with the centroid sampled on 1001 points", time_ns([&](int i) {
           double du = 0;
           engine.evaluate(&inputs[2 * static_cast<std::size_t>(i)], &du, 1001);
           return du;
         }, kCalls / 50));
  f::PdParameters p;
  f::IncrementalFuzzyPd pd(f::Engine(system), p);
  const long before = g_allocations;
  for (int i = 0; i < kSamples; ++i) {
    double du = 0;
    engine.evaluate(&inputs[2 * static_cast<std::size_t>(i)], &du, 0);
    engine.evaluate(&inputs[2 * static_cast<std::size_t>(i)], &du, 101);
    g_sink = du + pd.step(0.04 * inputs[2 * static_cast<std::size_t>(i)]).M;
  }
  const long allocations = g_allocations - before;
  std::printf("%-24s %9ld allocations in %d exact + %d sampled evaluations and %d PD steps\n", "fuzzy_eval_allocations",
              allocations, kSamples, kSamples, kSamples);
  std::printf("BENCH name=fuzzy_eval_allocations allocations=%ld target=0\n", allocations);
  report("fuzzy_pd_step", "IncrementalFuzzyPd::step(): one controller sample", time_ns([&](int i) {
           return pd.step(0.04 * inputs[2 * static_cast<std::size_t>(i)]).M;
         }));
  return 0;
}
