// The excitation FMU: y = u + e(t), an identification signal e (PRBS or multisine,
// dany/excitation.hpp) added to a signal passing through, e.g. fuzzy.M -> u, y -> gait.balance.M.
// e is a function of the FMU's time alone, evaluated at each communication point from the step's
// t + h (never accumulated), so any step size samples the same signal. y has direct feedthrough
// from u; e has none. docs/excitation.md.
#include "dany/excitation.hpp"
#include "dany/fmu/model.hpp"

#include <optional>
#include <string>
#include <vector>

namespace {

using namespace dany::fmu;
namespace x = dany::excitation;

class ExcitationModel : public Model {
 public:
  void declare(VariableTable& t) override {
    t.input("u", u_).unit("rad").description("the signal passing through (e.g. from fuzzy.M)");
    t.output("y", y_).unit("rad").depends_on({"u"}).description("u + e (e.g. to gait.balance.M)");
    t.output("e", e_).unit("rad").depends_on({}).description("the excitation alone, e(t) (record it for identification)");
    t.parameter("kind", p_.kind).description("1: PRBS (maximal-length LFSR), 2: multisine (random phases)");
    t.parameter("amplitude", p_.amplitude).unit("rad")
        .description("PRBS: e = +-amplitude; multisine: max |e| over a period = amplitude");
    t.parameter("f_min", p_.f_min).unit("Hz")
        .description("lower band edge: PRBS period (2^n - 1) T_b >= 1/f_min; multisine: lowest harmonic >= f_min");
    t.parameter("f_max", p_.f_max).unit("Hz")
        .description("upper band edge: PRBS bit time T_b = 1/(2.5 f_max); multisine: highest harmonic <= f_max");
    t.parameter("seed", p_.seed)
        .description("PRBS: initial LFSR state (seed mod (2^n - 1)) + 1; multisine: splitmix64 seed of the phases");
    t.parameter("start", p_.start).unit("s").description("e = 0 before this time; the signal's time origin");
    t.parameter("stop", p_.stop).unit("s").description("e = 0 from this time on; <= 0: never");
    t.parameter("enabled", p_.enabled).description("false: e = 0 and y = u");
    t.parameter("prbs_order", p_.prbs_order)
        .description("PRBS register length n in [3, 31]; 0: the smallest whose period reaches 1/f_min");
    t.parameter("period", p_.period).unit("s")
        .description("multisine period T (frequency grid 1/T); 0: 1/f_min");
    t.calculated_parameter("bit_time", bit_time_).unit("s").description("PRBS bit time T_b (0 for a multisine)");
    t.calculated_parameter("order", order_).description("PRBS register length n (0 for a multisine)");
    t.calculated_parameter("sequence_length", length_).description("PRBS bits per period, 2^n - 1 (0 for a multisine)");
    t.calculated_parameter("signal_period", signal_period_).unit("s")
        .description("period of e: PRBS (2^n - 1) T_b, multisine T");
    t.calculated_parameter("components", components_).description("multisine: number of harmonics in the band (0 for a PRBS)");
    t.calculated_parameter("component_amplitude", component_amplitude_).unit("rad")
        .description("multisine: amplitude of each cosine, amplitude / peak of the unit sum (0 for a PRBS)");
    t.default_experiment({0, 10, 1e-3, 0});
  }

  Status initialize(Logger& log) override {
    const std::vector<std::string> errors = x::parameter_errors(p_);
    for (const std::string& e : errors) log.error(e);
    if (!errors.empty()) return Status::Error;
    if (!signal_ || !same(signal_->parameters(), p_)) signal_.emplace(p_);  // the preview's, if still valid
    publish_design();
    initialized_ = true;
    time_ = 0;  // the adapter does not pass the start time to the model: see evaluate()
    return Status::OK;
  }

  void evaluate() override {
    if (!initialized_) {  // a preview with the parameters set so far (built again when they change)
      if (!signal_ || !same(signal_->parameters(), p_)) {
        signal_.reset();
        if (!x::parameter_errors(p_).empty()) {
          e_ = 0;
          y_ = u_;
          return;
        }
        signal_.emplace(p_);
        publish_design();
      }
    }
    e_ = signal_->at(time_);
    y_ = u_ + e_;
  }

  Status do_step(double t, double h, Logger& log) override {
    if (h > checked_step_) {  // a step the signal may not fit in (once per larger step size)
      const std::vector<std::string> errors = x::step_errors(p_, signal_->design(), h);
      for (const std::string& e : errors) log.error(e);
      if (!errors.empty()) return Status::Error;
      checked_step_ = h;
    }
    time_ = t + h;
    return Status::OK;
  }

 private:
  static bool same(const x::Parameters& a, const x::Parameters& b) {
    return a.kind == b.kind && a.amplitude == b.amplitude && a.f_min == b.f_min && a.f_max == b.f_max &&
           a.seed == b.seed && a.start == b.start && a.stop == b.stop && a.enabled == b.enabled &&
           a.prbs_order == b.prbs_order && a.period == b.period;
  }

  void publish_design() {
    const x::Design& d = signal_->design();
    bit_time_ = d.bit_time;
    order_ = d.order;
    length_ = static_cast<int>(d.length);
    signal_period_ = d.period;
    components_ = static_cast<int>(d.harmonics.size());
    component_amplitude_ = d.component_amplitude;
  }

  double u_ = 0, y_ = 0, e_ = 0;
  x::Parameters p_;
  double bit_time_ = 0, signal_period_ = 0, component_amplitude_ = 0;
  int order_ = 0, length_ = 0, components_ = 0;
  // The time of the outputs: the end of the last step; 0 in initialisation mode (the model
  // interface has no start time: e(0) there, exact for experiments starting at 0).
  double time_ = 0;
  double checked_step_ = 0;
  bool initialized_ = false;
  std::optional<x::Excitation> signal_;
};

}  // namespace

DANY_FMU(ExcitationModel, "excitation", "Identification excitation y = u + e(t): PRBS (maximal-length LFSR) or multisine")
