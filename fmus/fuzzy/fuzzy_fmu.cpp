// The fuzzy balance controller FMU: the incremental fuzzy PD of dany/fuzzy_pd.hpp on the lateral
// ZMP, with its rule base, sets and defuzzification read from an FCL file at initialisation.
// One controller sample per communication step (the balance loop's sample time, e.g. 20 ms); the
// step uses the inputs set before it, so no output has direct feedthrough. docs/fuzzy.md.
#include "dany/fcl.hpp"
#include "dany/fmu/model.hpp"
#include "dany/fuzzy_pd.hpp"
#include "dany/measured_zmp.hpp"

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace {

using namespace dany::fmu;
namespace f = dany::fuzzy;
namespace fs = std::filesystem;

constexpr const char* kDefaultFcl = "macvicar_whelan.fcl";

// Where fcl_file is looked for (docs/fuzzy.md): an absolute path as it is; "./x" or "../x" in the
// working directory; any other relative path in resources/ first, then in the working directory.
std::vector<fs::path> candidates(const std::string& file, const std::string& resource_dir) {
  const fs::path p(file);
  if (p.is_absolute()) return {p};
  const bool explicit_cwd = file.rfind("./", 0) == 0 || file.rfind("../", 0) == 0;
  std::vector<fs::path> c;
  if (!explicit_cwd && !resource_dir.empty()) c.push_back(fs::path(resource_dir) / p);
  c.push_back(fs::current_path() / p);
  return c;
}

class FuzzyModel : public Model {
 public:
  void declare(VariableTable& t) override {
    t.input("zmp_ref", zmp_ref_).unit("m").description("lateral ZMP reference (from gait.zmp_ref.y)");
    t.input("zmp", zmp_).unit("m").description("lateral ZMP in the same frame (robot.zmp_ctrl.y or zmp_plant.zmp)");
    t.output("M", M_).unit("rad").depends_on({})
        .description("balance output M(k) = clamp(M(k-1) + dU(k), M_min, M_max) (to gait.balance.M)");
    t.output("e", e_).unit("m").depends_on({}).description("error zmp_ref - zmp of the last sample (zmp through zmp_filter)");
    t.output("de", de_).unit("m").depends_on({}).description("change of the error since the sample before");
    t.output("dU", dU_).unit("rad").depends_on({}).description("the last increment Gdu * du, before the clamp");
    t.output("zmp_filtered", zmp_filtered_).unit("m").depends_on({})
        .description("the ZMP of the last sample as the controller read it: zmp through zmp_filter");
    t.parameter("Ge", p_.Ge).unit("1/m").description("error gain: e_n = clip(Ge e, -1, 1)");
    t.parameter("Gde", p_.Gde).unit("1/m").description("error-change gain: de_n = clip(Gde de, -1, 1)");
    t.parameter("Gdu", p_.Gdu).unit("rad").description("increment gain: dU = Gdu du (< 0: M > 0 moves the ZMP to -y)");
    t.parameter("M_min", p_.M_min).unit("rad").description("lower clamp of M");
    t.parameter("M_max", p_.M_max).unit("rad").description("upper clamp of M");
    t.parameter("M0", p_.M0).unit("rad").description("M before the first sample (kept when disabled)");
    t.parameter("enabled", p_.enabled).description("false: the controller is off and M stays M0");
    t.parameter("defuzz_resolution", p_.defuzz_resolution)
        .description("0: exact centroid; N > 0: centroid sampled on N points (for comparison with other engines)");
    t.parameter("zmp_filter", p_.zmp_filter).unit("s")
        .description("time constant of a first-order low-pass on the measured zmp before e is formed (0: the raw sample)");
    t.parameter("fcl_file", fcl_file_)
        .description("the FCL rule base: a file in resources/, or a path (absolute, or relative to the working directory)");
    t.default_experiment({0, 10, 0.02, 0});
  }

  Status initialize(Logger& log) override {
    const std::vector<std::string> errors = f::parameter_errors(p_);
    for (const std::string& e : errors) log.error(e);
    if (!errors.empty()) return Status::Error;
    try {
      pd_.emplace(f::Engine(f::load_fcl(find_fcl(), fcl_file_)), p_);
    } catch (const std::exception& e) {
      log.error(e.what());
      return Status::Error;
    }
    measured_ = f::MeasuredZmp(p_.zmp_filter);
    measured_.reset(zmp_);
    pd_->reset(zmp_ref_ - zmp_);
    publish();
    return Status::OK;
  }

  void evaluate() override {
    if (!pd_) {  // initialisation mode: the start, with the inputs set so far
      M_ = p_.M0;
      e_ = zmp_ref_ - zmp_;
      de_ = dU_ = 0;
      zmp_filtered_ = zmp_;
    }
  }

  Status do_step(double, double h, Logger&) override {
    pd_->step(zmp_ref_ - measured_.step(zmp_, h));
    publish();
    return Status::OK;
  }

 private:
  std::string find_fcl() const {
    if (fcl_file_.empty()) throw f::FclError("fcl_file", 0, "is empty: give a file in resources/ or a path");
    const std::vector<fs::path> paths = candidates(fcl_file_, resource_dir());
    std::string tried;
    for (const fs::path& p : paths) {
      std::error_code ec;
      if (fs::is_regular_file(p, ec)) return p.string();
      tried += (tried.empty() ? "'" : ", '") + p.string() + "'";
    }
    throw f::FclError(fcl_file_, 0, "file not found (looked for " + tried + ")");
  }

  void publish() {
    const f::PdSample& s = pd_->last();
    M_ = s.M;
    e_ = s.e;
    de_ = s.de;
    dU_ = s.dU;
    zmp_filtered_ = measured_.value();
  }

  double zmp_ref_ = 0, zmp_ = 0;
  double M_ = 0, e_ = 0, de_ = 0, dU_ = 0, zmp_filtered_ = 0;
  f::PdParameters p_;
  std::string fcl_file_ = kDefaultFcl;
  std::optional<f::IncrementalFuzzyPd> pd_;
  f::MeasuredZmp measured_;
};

}  // namespace

DANY_FMU(FuzzyModel, "fuzzy", "Incremental fuzzy PD balance controller of the lateral ZMP (Mamdani rule base in FCL)")
