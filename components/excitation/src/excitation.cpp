#include "dany/excitation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace dany::excitation {

namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kPi = kTwoPi / 2;
constexpr int kGridPerHarmonic = 16;  // multisine peak search: grid points per period of k_max

template <class... A>
std::string cat(const A&... parts) {
  std::ostringstream s;
  s.precision(10);
  (s << ... << parts);
  return s.str();
}

double tolerance(double t) { return kTimeTolerance * std::max(1.0, std::fabs(t)); }

// The multisine's period and harmonic range for valid band parameters (k_hi < k_lo: none).
struct Grid {
  double period = 0;
  long long k_lo = 0, k_hi = 0;
};
Grid harmonic_grid(const Parameters& p) {
  Grid g;
  g.period = p.period > 0 ? p.period : 1 / p.f_min;
  g.k_lo = std::max(1LL, static_cast<long long>(std::ceil(p.f_min * g.period - 1e-9)));
  const double top = std::floor(p.f_max * g.period + 1e-9);
  g.k_hi = top > 1e15 ? static_cast<long long>(1e15) : static_cast<long long>(top);
  return g;
}

// The smallest PRBS order whose period (2^n - 1) T_b reaches 1 / f_min (kMaxOrder + 1: none).
int needed_order(const Parameters& p) {
  const double bits = kClockPerBand * p.f_max / p.f_min;  // (2^n - 1) >= f_clock / f_min
  for (int n = kMinOrder; n <= kMaxOrder; ++n) {
    if (static_cast<double>((1ULL << n) - 1) >= bits * (1 - 1e-12)) return n;
  }
  return kMaxOrder + 1;
}

}  // namespace

const std::vector<int>& prbs_taps(int n) {
  // XAPP052 table 3, n = 3..31 (the taps are the exponents of x^n + ... + 1 besides 0).
  static const std::vector<std::vector<int>> table = {
      {3, 2}, {4, 3}, {5, 3}, {6, 5}, {7, 6}, {8, 6, 5, 4}, {9, 5}, {10, 7}, {11, 9}, {12, 6, 4, 1},
      {13, 4, 3, 1}, {14, 5, 3, 1}, {15, 14}, {16, 15, 13, 4}, {17, 14}, {18, 11}, {19, 6, 2, 1},
      {20, 17}, {21, 19}, {22, 21}, {23, 18}, {24, 23, 22, 17}, {25, 22}, {26, 6, 2, 1},
      {27, 5, 2, 1}, {28, 25}, {29, 27}, {30, 6, 4, 1}, {31, 28}};
  if (n < kMinOrder || n > kMaxOrder) throw std::out_of_range(cat("PRBS order ", n, " is not in [3, 31]"));
  return table[static_cast<std::size_t>(n - kMinOrder)];
}

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::vector<std::string> parameter_errors(const Parameters& p) {
  std::vector<std::string> e;
  const bool prbs = p.kind == static_cast<int>(Kind::Prbs);
  const bool multisine = p.kind == static_cast<int>(Kind::Multisine);
  if (!prbs && !multisine) e.push_back(cat("kind = ", p.kind, " is infeasible: it must be 1 (PRBS) or 2 (multisine)"));
  if (!(p.amplitude >= 0) || !std::isfinite(p.amplitude)) {
    e.push_back(cat("amplitude = ", p.amplitude, " rad is infeasible: it must be >= 0"));
  }
  const bool f_min_ok = p.f_min > 0 && std::isfinite(p.f_min);
  if (!f_min_ok) e.push_back(cat("f_min = ", p.f_min, " Hz is infeasible: it must be > 0"));
  if (!(p.f_max > 0) || !std::isfinite(p.f_max)) {
    e.push_back(cat("f_max = ", p.f_max, " Hz is infeasible: it must be > 0"));
  } else if (f_min_ok && !(p.f_max > p.f_min)) {
    e.push_back(cat("f_max = ", p.f_max, " Hz is infeasible: it must be > f_min = ", p.f_min, " Hz"));
  }
  if (!std::isfinite(p.start)) e.push_back(cat("start = ", p.start, " s is infeasible: it must be finite"));
  if (!std::isfinite(p.stop)) {
    e.push_back(cat("stop = ", p.stop, " s is infeasible: it must be finite (<= 0: never)"));
  } else if (p.stop > 0 && !(p.stop > p.start)) {
    e.push_back(cat("stop = ", p.stop, " s is infeasible: it must be > start = ", p.start, " s (or <= 0: never)"));
  }
  if (!e.empty()) return e;

  if (prbs) {
    if (p.prbs_order != 0 && (p.prbs_order < kMinOrder || p.prbs_order > kMaxOrder)) {
      e.push_back(cat("prbs_order = ", p.prbs_order, " is infeasible: it must be 0 (automatic) or in [3, 31]"));
      return e;
    }
    const int need = needed_order(p);
    const double bit_time = 1 / (kClockPerBand * p.f_max);
    if (need > kMaxOrder) {
      e.push_back(cat("f_min = ", p.f_min, " Hz is infeasible: the longest PRBS (order 31, period (2^31 - 1) T_b = ",
                      2147483647.0 * bit_time, " s at T_b = 1/(2.5 f_max) = ", bit_time,
                      " s) reaches only f_min >= ", 1 / (2147483647.0 * bit_time), " Hz"));
    } else if (p.prbs_order != 0 && p.prbs_order < need) {
      e.push_back(cat("prbs_order = ", p.prbs_order, " is infeasible: its period (2^", p.prbs_order, " - 1) T_b = ",
                      static_cast<double>((1ULL << p.prbs_order) - 1) * bit_time, " s does not reach 1/f_min = ",
                      1 / p.f_min, " s; it must be >= ", need, " (or 0: automatic)"));
    }
  } else {
    if (!(p.period >= 0) || !std::isfinite(p.period)) {
      e.push_back(cat("period = ", p.period, " s is infeasible: it must be >= 0 (0: 1/f_min)"));
      return e;
    }
    const Grid g = harmonic_grid(p);
    if (g.k_hi < g.k_lo) {
      e.push_back(cat("period = ", g.period, " s is infeasible: no harmonic k/period lies in [f_min, f_max] = [", p.f_min,
                      ", ", p.f_max, "] Hz; it must be >= 1/(f_max - f_min) = ", 1 / (p.f_max - p.f_min),
                      " s (or 0: 1/f_min)"));
    } else if (g.k_hi > kMaxHarmonic) {
      const char* who = p.period > 0 ? "period" : "f_min";
      const double value = p.period > 0 ? p.period : p.f_min;
      const char* unit = p.period > 0 ? " s" : " Hz";
      const std::string limit = p.period > 0 ? cat("period <= ", kMaxHarmonic, "/f_max = ", kMaxHarmonic / p.f_max, " s")
                                             : cat("f_min >= f_max/", kMaxHarmonic, " = ", p.f_max / kMaxHarmonic, " Hz");
      e.push_back(cat(who, " = ", value, unit, " is infeasible: the highest harmonic f_max * period = ", g.k_hi,
                      " exceeds ", kMaxHarmonic, "; it must be ", limit));
    }
  }
  return e;
}

double multisine_sum(const std::vector<int>& harmonics, const std::vector<double>& phases, double x) {
  double s = 0;
  for (std::size_t i = 0; i < harmonics.size(); ++i) s += std::cos(kTwoPi * harmonics[i] * x + phases[i]);
  return s;
}

double multisine_peak(const std::vector<int>& harmonics, const std::vector<double>& phases) {
  if (harmonics.empty()) return 0;
  const int k_max = harmonics.back();
  const std::size_t m = static_cast<std::size_t>(std::max(64, kGridPerHarmonic * k_max));
  // cos(2 pi k j / m + phi) from a table of cos and sin of 2 pi i / m (i = k j mod m): exact
  // grid angles, no accumulated rotation.
  std::vector<double> c(m), s(m), a(harmonics.size()), b(harmonics.size());
  for (std::size_t i = 0; i < m; ++i) {
    c[i] = std::cos(kTwoPi * static_cast<double>(i) / static_cast<double>(m));
    s[i] = std::sin(kTwoPi * static_cast<double>(i) / static_cast<double>(m));
  }
  for (std::size_t i = 0; i < harmonics.size(); ++i) {
    a[i] = std::cos(phases[i]);
    b[i] = std::sin(phases[i]);
  }
  std::vector<double> grid(m);
  double top = 0;
  for (std::size_t j = 0; j < m; ++j) {
    double sum = 0;
    for (std::size_t i = 0; i < harmonics.size(); ++i) {
      const std::size_t idx = (static_cast<std::size_t>(harmonics[i]) * j) % m;
      sum += a[i] * c[idx] - b[i] * s[idx];
    }
    grid[j] = sum;
    top = std::max(top, std::fabs(sum));
  }
  // Near the global maximum t* the nearest grid point is within h/2 (h = 1/m); there |s| drops
  // at most max|s''| (h/2)^2 / 2 <= P (2 pi k_max)^2 h^2 / 8 = delta P (Bernstein's inequality
  // for a trigonometric polynomial of degree k_max). So every grid local maximum of |s| at or
  // above (1 - delta) top is refined; the others cannot exceed top.
  const double h = 1.0 / static_cast<double>(m);
  const double delta = 0.5 * std::pow(kPi * k_max * h, 2);
  double peak = top;
  for (std::size_t j = 0; j < m; ++j) {
    const double v = std::fabs(grid[j]);
    if (v < (1 - delta) * top - 1e-12) continue;
    if (v < std::fabs(grid[(j + m - 1) % m]) || v < std::fabs(grid[(j + 1) % m])) continue;
    const double sign = grid[j] >= 0 ? 1.0 : -1.0;
    const auto f = [&](double x) { return sign * multisine_sum(harmonics, phases, x); };
    // Golden-section search for the maximum of sign * s on [x_{j-1}, x_{j+1}].
    const double g = 0.5 * (std::sqrt(5.0) - 1);
    double lo = (static_cast<double>(j) - 1) * h, hi = (static_cast<double>(j) + 1) * h;
    double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    double f1 = f(x1), f2 = f(x2);
    for (int it = 0; it < 100 && hi - lo > 1e-16; ++it) {
      if (f1 < f2) {
        lo = x1;
        x1 = x2;
        f1 = f2;
        x2 = lo + g * (hi - lo);
        f2 = f(x2);
      } else {
        hi = x2;
        x2 = x1;
        f2 = f1;
        x1 = hi - g * (hi - lo);
        f1 = f(x1);
      }
    }
    peak = std::max({peak, f1, f2});
  }
  return peak;
}

Design design(const Parameters& p) {
  const std::vector<std::string> errors = parameter_errors(p);
  if (!errors.empty()) throw std::invalid_argument(errors.front());
  Design d;
  if (p.kind == static_cast<int>(Kind::Prbs)) {
    d.kind = Kind::Prbs;
    d.bit_time = 1 / (kClockPerBand * p.f_max);
    d.order = p.prbs_order != 0 ? p.prbs_order : needed_order(p);
    d.length = static_cast<std::uint32_t>((1ULL << d.order) - 1);
    const long long n = static_cast<long long>(d.length);
    d.initial_state = static_cast<std::uint32_t>(((static_cast<long long>(p.seed) % n) + n) % n + 1);
    d.period = static_cast<double>(d.length) * d.bit_time;
  } else {
    d.kind = Kind::Multisine;
    const Grid g = harmonic_grid(p);
    d.period = g.period;
    std::uint64_t state = static_cast<std::uint64_t>(static_cast<std::int64_t>(p.seed));
    for (long long k = g.k_lo; k <= g.k_hi; ++k) {
      d.harmonics.push_back(static_cast<int>(k));
      const double u = static_cast<double>(splitmix64(state) >> 11) * 0x1.0p-53;  // [0, 1)
      d.phases.push_back(kTwoPi * u);
    }
    d.peak = multisine_peak(d.harmonics, d.phases);
    d.component_amplitude = p.amplitude / d.peak;
  }
  return d;
}

std::vector<std::string> step_errors(const Parameters& p, const Design& d, double h) {
  std::vector<std::string> e;
  if (d.kind == Kind::Prbs) {
    if (d.bit_time < h * (1 - kTimeTolerance)) {
      e.push_back(cat("f_max = ", p.f_max, " Hz is above what the communication step h = ", h,
                      " s can represent: the PRBS bit time T_b = 1/(2.5 f_max) = ", d.bit_time,
                      " s must be >= h, so f_max <= 1/(2.5 h) = ", 1 / (kClockPerBand * h), " Hz"));
    }
  } else {
    const double highest = d.harmonics.back() / d.period;
    if (!(highest * h < 0.5)) {
      e.push_back(cat("f_max = ", p.f_max, " Hz is above what the communication step h = ", h,
                      " s can represent: the highest component ", highest,
                      " Hz must be below the Nyquist frequency 1/(2 h) = ", 0.5 / h, " Hz"));
    }
  }
  return e;
}

Excitation::Excitation(const Parameters& p) : p_(p), d_(excitation::design(p)) {
  if (d_.kind == Kind::Prbs) {
    mask_ = d_.length;  // 2^n - 1: the n stages
    for (int tap : prbs_taps(d_.order)) tap_mask_ |= 1U << (tap - 1);
    cache_index_ = 0;
    cache_state_ = d_.initial_state;
  }
}

int Excitation::bit(std::uint64_t k) {
  k %= d_.length;
  if (k < cache_index_) {
    cache_index_ = 0;
    cache_state_ = d_.initial_state;
  }
  for (; cache_index_ < k; ++cache_index_) {
    std::uint32_t x = cache_state_ & tap_mask_, feedback = 0;
    while (x) {  // parity of the tapped stages
      feedback ^= 1U;
      x &= x - 1;
    }
    cache_state_ = ((cache_state_ << 1) | feedback) & mask_;
  }
  return static_cast<int>((cache_state_ >> (d_.order - 1)) & 1U);
}

double Excitation::at(double t) {
  if (!p_.enabled || p_.amplitude == 0) return 0;
  const double eps = tolerance(t);
  const double tau = t - p_.start;
  if (tau < -eps) return 0;
  if (p_.stop > 0 && t >= p_.stop - eps) return 0;
  if (d_.kind == Kind::Prbs) {
    const double index = std::floor((std::max(tau, 0.0) + eps) / d_.bit_time);
    return bit(static_cast<std::uint64_t>(index)) ? p_.amplitude : -p_.amplitude;
  }
  // The phase of the period: tau / T reduced to [0, 1) first, so that long runs keep precision.
  const double x = tau / d_.period;
  return d_.component_amplitude * multisine_sum(d_.harmonics, d_.phases, x - std::floor(x));
}

}  // namespace dany::excitation
