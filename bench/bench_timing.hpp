// Timing helpers of the native benchmarks: the best-of-kRepeats time per call, and the report
// lines (human-readable, and "BENCH name=<metric> ns_per_call=<x> [target_ns=<y>]" for bench/run.py).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace dany::bench {

constexpr int kSamples = 1024;  // distinct inputs, cycled, so nothing is constant-folded
constexpr int kCalls = 400000;  // calls per repeat
constexpr int kRepeats = 5;     // the fastest repeat is reported (least disturbed by the OS)

inline volatile double g_sink;  // results flow here so the optimiser cannot drop the work

// Best-of-kRepeats nanoseconds per call of body(i) (i cycles through 0 .. samples-1), where body
// returns a value to accumulate.
template <class Body>
double time_ns(Body&& body, int calls = kCalls, int samples = kSamples) {
  double best = 1e300;
  for (int r = 0; r < kRepeats; ++r) {
    double acc = 0;
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; ++i) acc += body(i % samples);
    const auto stop = std::chrono::steady_clock::now();
    g_sink = acc;
    best = std::min(best, std::chrono::duration<double, std::nano>(stop - start).count() / calls);
  }
  return best;
}

inline void report(const char* name, const char* what, double ns, double target_ns = 0) {
  if (target_ns > 0) {
    std::printf("%-24s %9.1f ns/call  (target %.0f ns: %s)  %s\n", name, ns, target_ns,
                ns <= target_ns ? "met" : "MISSED", what);
    std::printf("BENCH name=%s ns_per_call=%.1f target_ns=%.0f\n", name, ns, target_ns);
  } else {
    std::printf("%-24s %9.1f ns/call  %s\n", name, ns, what);
    std::printf("BENCH name=%s ns_per_call=%.1f\n", name, ns);
  }
}

}  // namespace dany::bench
