// Excitation signals for system identification (docs/excitation.md): a pseudo-random binary
// sequence (PRBS, a maximal-length LFSR) or a multisine on the harmonic grid of its period, with
// the band [f_min, f_max], the amplitude and the seed as parameters. Pure C++17: no FMI, no I/O.
//
// e(t) is a function of the time t alone (never accumulated over steps), so every step size
// samples the same signal:
//   tau = t - start; e = 0 if disabled, if tau < 0 or (stop > 0 and t >= stop);
//   PRBS:      e = +amplitude if bit floor(tau / T_b) of the m-sequence is 1, else -amplitude,
//              T_b = 1 / (2.5 f_max); the order n is the smallest with (2^n - 1) T_b >= 1 / f_min;
//   multisine: e = c * sum_k cos(2 pi k tau / T + phi_k) over the harmonics k / T in
//              [f_min, f_max], T = period (0: 1 / f_min), phi_k uniform in [0, 2 pi) from
//              splitmix64(seed), c such that max over t of |e| is exactly the amplitude.
// Times within 1e-9 max(1, |t|) s of start, stop or a bit boundary count as past it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dany::excitation {

enum class Kind : int { Prbs = 1, Multisine = 2 };

struct Parameters {
  int kind = static_cast<int>(Kind::Prbs);
  double amplitude = 0.02;  // PRBS: +-amplitude; multisine: the peak of |e| [rad]
  double f_min = 0.2;       // lower band edge [Hz], > 0
  double f_max = 10;        // upper band edge [Hz], > f_min
  int seed = 1;             // PRBS: initial LFSR state; multisine: the random phases
  double start = 0;         // e = 0 before [s]
  double stop = 0;          // e = 0 from then on; <= 0: never [s]
  bool enabled = true;      // false: e = 0
  int prbs_order = 0;       // PRBS register length n; 0: the smallest that reaches f_min
  double period = 0;        // multisine period T [s]; 0: 1 / f_min
};

constexpr double kClockPerBand = 2.5;  // PRBS: f_clock = 1 / T_b = 2.5 f_max
constexpr int kMinOrder = 3, kMaxOrder = 31;
constexpr int kMaxHarmonic = 2000;  // multisine: f_max * T at most this
constexpr double kTimeTolerance = 1e-9;  // relative, see above

// The feedback taps of a maximal-length n-stage LFSR, n in [kMinOrder, kMaxOrder], from Xilinx
// XAPP052 (Alfke, "Efficient Shift Registers, LFSR Counters, and Long Pseudo-Random Sequence
// Generators", 1996), table 3: e.g. {11, 9} for n = 11, the polynomial x^11 + x^9 + 1.
const std::vector<int>& prbs_taps(int n);

// splitmix64 (Steele, Lea, Flood 2014; the reference code of Vigna): advances state, returns the
// next 64-bit output.
std::uint64_t splitmix64(std::uint64_t& state);

// One message per infeasible parameter, naming it and its feasible limit; empty if all are fine.
std::vector<std::string> parameter_errors(const Parameters& p);

// What the signal is, derived from valid parameters.
struct Design {
  Kind kind = Kind::Prbs;
  // PRBS
  double bit_time = 0;                // T_b [s]
  int order = 0;                      // n
  std::uint32_t length = 0;           // 2^n - 1 bits per period
  std::uint32_t initial_state = 0;    // the register at bit 0: (seed mod (2^n - 1)) + 1
  // multisine
  std::vector<int> harmonics;         // k, ascending: the frequencies k / period
  std::vector<double> phases;         // phi_k [rad], in [0, 2 pi)
  double peak = 0;                    // max over t of |sum_k cos(2 pi k t / T + phi_k)|
  double component_amplitude = 0;     // c = amplitude / peak [rad]
  // both
  double period = 0;                  // PRBS: length * T_b; multisine: T [s]
};

// Throws std::invalid_argument (the first of parameter_errors) for infeasible parameters.
Design design(const Parameters& p);

// The unscaled multisine sum_k cos(2 pi k x + phi_k) at x = tau / T, and the peak of its absolute
// value over one period: a grid of 16 k_max points per period, then every grid maximum that can
// hide the global one (Bernstein's inequality) refined by golden-section search.
double multisine_sum(const std::vector<int>& harmonics, const std::vector<double>& phases, double x);
double multisine_peak(const std::vector<int>& harmonics, const std::vector<double>& phases);

// Messages for a communication step h that cannot represent the signal (PRBS: T_b < h; multisine:
// the highest component at or above the Nyquist frequency 1 / (2 h)); empty if h is fine.
std::vector<std::string> step_errors(const Parameters& p, const Design& d, double h);

class Excitation {
 public:
  explicit Excitation(const Parameters& p);
  const Parameters& parameters() const { return p_; }
  const Design& design() const { return d_; }
  // e(t) [rad].
  double at(double t);
  // The PRBS bit (0 or 1) of clock k >= 0: the last stage of the register after k shifts.
  int bit(std::uint64_t k);

 private:
  Parameters p_;
  Design d_;
  std::uint32_t mask_ = 0, tap_mask_ = 0;
  // The register after cache_index_ shifts (bits only move forward; going back restarts).
  std::uint64_t cache_index_ = 0;
  std::uint32_t cache_state_ = 0;
};

}  // namespace dany::excitation
