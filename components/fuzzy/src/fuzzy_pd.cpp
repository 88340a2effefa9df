#include "dany/fuzzy_pd.hpp"

#include "dany/fcl.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace dany::fuzzy {

namespace {

std::string fmt(double x) {
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

std::string names(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& n : v) s += (s.empty() ? "'" : ", '") + n + "'";
  return s.empty() ? "none" : s;
}

}  // namespace

std::vector<std::string> parameter_errors(const PdParameters& p) {
  std::vector<std::string> errors;
  const auto gain = [&](const char* name, double value, const char* unit) {
    if (!(std::isfinite(value) && value >= 0)) {
      errors.push_back(std::string("infeasible parameter ") + name + " = " + fmt(value) + " " + unit +
                       ": must be finite and >= 0");
    }
  };
  gain("Ge", p.Ge, "1/m");
  gain("Gde", p.Gde, "1/m");
  if (!std::isfinite(p.Gdu)) errors.push_back("infeasible parameter Gdu = " + fmt(p.Gdu) + " rad: must be finite");
  if (!(std::isfinite(p.M_min) && std::isfinite(p.M_max) && p.M_min < p.M_max)) {
    errors.push_back("infeasible parameters M_min = " + fmt(p.M_min) + " rad, M_max = " + fmt(p.M_max) +
                     " rad: both must be finite and M_min < M_max");
  } else if (!(p.M0 >= p.M_min && p.M0 <= p.M_max)) {
    errors.push_back("infeasible parameter M0 = " + fmt(p.M0) + " rad: must be within [M_min, M_max] = [" +
                     fmt(p.M_min) + ", " + fmt(p.M_max) + "] rad");
  }
  if (!(std::isfinite(p.zmp_filter) && p.zmp_filter >= 0)) {
    errors.push_back("infeasible parameter zmp_filter = " + fmt(p.zmp_filter) +
                     " s: must be finite and >= 0 (0: the raw ZMP)");
  }
  if (p.defuzz_resolution < 0) {
    errors.push_back("infeasible parameter defuzz_resolution = " + std::to_string(p.defuzz_resolution) +
                     ": must be >= 0 (0: exact centroid, N > 0: N samples)");
  }
  return errors;
}

void check_controller_variables(const FuzzySystem& system) {
  std::vector<std::string> inputs, outputs;
  for (const InputVariable& v : system.inputs) inputs.push_back(v.name);
  for (const OutputVariable& v : system.outputs) outputs.push_back(v.name);
  // Compared by folded name: FCL names are case-insensitive, so "dU" is the output du.
  std::vector<std::string> want_in = {fold_name(kErrorInput), fold_name(kErrorRateInput)};
  std::vector<std::string> given_in;
  for (const std::string& n : inputs) given_in.push_back(fold_name(n));
  std::sort(given_in.begin(), given_in.end());
  std::sort(want_in.begin(), want_in.end());
  if (given_in != want_in || outputs.size() != 1 || !same_name(outputs[0], kIncrementOutput)) {
    throw FclError(system.source, system.line,
                   std::string("the controller needs VAR_INPUT ") + kErrorInput + " and " + kErrorRateInput +
                       " and VAR_OUTPUT " + kIncrementOutput + " (the scaled error, its change and the scaled"
                       " increment), but the function block declares VAR_INPUT " + names(inputs) +
                       " and VAR_OUTPUT " + names(outputs));
  }
}

IncrementalFuzzyPd::IncrementalFuzzyPd(Engine engine, const PdParameters& p) : engine_(std::move(engine)), p_(p) {
  check_controller_variables(engine_.system());
  e_index_ = engine_.input_index(kErrorInput);
  de_index_ = engine_.input_index(kErrorRateInput);
  reset(0);
}

void IncrementalFuzzyPd::reset(double e0) {
  e_prev_ = e0;
  s_ = PdSample{};
  s_.e = e0;
  s_.M = p_.M0;
}

const PdSample& IncrementalFuzzyPd::step(double e) {
  s_.e = e;
  s_.de = e - e_prev_;
  e_prev_ = e;
  s_.e_n = std::clamp(p_.Ge * s_.e, -1.0, 1.0);
  s_.de_n = std::clamp(p_.Gde * s_.de, -1.0, 1.0);
  s_.clamped = false;
  if (!p_.enabled) {
    s_.du_n = 0;
    s_.dU = 0;
    return s_;
  }
  double in[2];
  in[e_index_] = s_.e_n;
  in[de_index_] = s_.de_n;
  engine_.evaluate(in, &s_.du_n, p_.defuzz_resolution);
  s_.dU = p_.Gdu * s_.du_n;
  const double M = s_.M + s_.dU;
  s_.clamped = M < p_.M_min || M > p_.M_max;
  s_.M = std::clamp(M, p_.M_min, p_.M_max);
  return s_;
}

}  // namespace dany::fuzzy
