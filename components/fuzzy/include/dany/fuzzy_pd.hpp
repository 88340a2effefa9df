// The incremental fuzzy PD controller of the balance loop (thesis section 4.3, Fig. 4.13), one
// sample per call:
//   e(k)  = zmp_ref - zmp,             de(k) = e(k) - e(k-1)                      [m]
//   e_n   = clip(Ge e, -1, 1),         de_n  = clip(Gde de, -1, 1)
//   du_n  = Mamdani(e_n, de_n)         (the FCL's inputs e, de and output du)
//   dU(k) = Gdu du_n                                                              [rad]
//   M(k)  = clamp(M(k-1) + dU(k), M_min, M_max)                                   [rad]
// Anti-windup: the stored state is the clamped M itself (velocity form), so the part of an
// increment beyond a limit is dropped, and the first increment back leaves the limit at once;
// there is no hidden integrator to wind up. docs/fuzzy.md gives the signs and the default gains.
#pragma once

#include "dany/fuzzy_engine.hpp"

#include <string>
#include <vector>

namespace dany::fuzzy {

struct PdParameters {
  // Defaults and their reasoning: docs/fuzzy.md.
  double Ge = 20;       // [1/m]: |e| >= 5 cm saturates
  double Gde = 5;       // [1/m]: |de| >= 20 cm per sample saturates
  double Gdu = -0.015;  // [rad]: < 0 because a positive M moves the ZMP to -y (docs/gait.md)
  double M_min = -0.4, M_max = 0.4;  // [rad]
  double M0 = 0;        // [rad] M before the first sample
  bool enabled = true;  // false: M stays M0
  int defuzz_resolution = 0;  // 0: exact centroid; N > 0: sampled on N points
  double zmp_filter = 0;      // [s] time constant of the measured ZMP's low-pass (measured_zmp.hpp); 0: off
};

// One message per infeasible parameter, naming it and its limit; empty if all are feasible.
std::vector<std::string> parameter_errors(const PdParameters& p);

// The FCL variables the controller drives and reads.
inline constexpr const char* kErrorInput = "e";
inline constexpr const char* kErrorRateInput = "de";
inline constexpr const char* kIncrementOutput = "du";

// Throws FclError (at the FUNCTION_BLOCK line) unless the inputs are exactly e and de and the
// outputs exactly du.
void check_controller_variables(const FuzzySystem& system);

struct PdSample {
  double e = 0, de = 0;      // [m]
  double e_n = 0, de_n = 0;  // scaled and clipped
  double du_n = 0;           // the fuzzy system's output
  double dU = 0;             // Gdu du_n, before the clamp [rad] (0 when disabled)
  double M = 0;              // [rad]
  bool clamped = false;      // M(k-1) + dU(k) was outside [M_min, M_max]
};

class IncrementalFuzzyPd {
 public:
  // The parameters must be feasible (parameter_errors empty); throws FclError if the system
  // lacks the controller's variables.
  IncrementalFuzzyPd(Engine engine, const PdParameters& p);

  // Start: M = M0 and e(k-1) = e0, the error before the first sample.
  void reset(double e0);
  const PdSample& step(double e);
  const PdSample& last() const { return s_; }

 private:
  Engine engine_;
  PdParameters p_;
  int e_index_ = 0, de_index_ = 1;
  double e_prev_ = 0;
  PdSample s_;
};

}  // namespace dany::fuzzy
