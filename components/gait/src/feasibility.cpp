// check_parameters(): the range of every gait parameter, then whether the inverse kinematics
// reaches the whole walk, with the blame put on one parameter and its feasible limit.
#include "dany/gait.hpp"
#include "problem_text.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace dany::gait {
namespace {

constexpr int kSamplesPerPhase = 32;  // IK checks per double support, single support, final stance
constexpr double kBisectTol = 1e-6;   // m: precision of a reported limit
constexpr double kScanStep = 1e-3;    // m: hip heights tried when looking for a standing height
constexpr double kBalanceProbe = 0.1; // rad: the M with which the balance offset is verified
constexpr double kCheckTol = 1e-9;    // m and rad

using detail::format;
using detail::infeasible;

// Walks of more than 7 steps repeat steps 2 .. steps-3 exactly (relative to the waist), so a walk
// of 6 or 7 steps (same parity: the same leg swings last) visits every configuration.
int checked_steps(int steps) { return steps <= 7 ? steps : 6 + steps % 2; }

struct Failure {
  double t;  // in the real walk
  std::string why;
};

// The first sampled instant at which the IK fails, if any.
std::optional<Failure> first_failure(const kin::RobotModel& robot, const GaitParameters& p) {
  GaitParameters reduced = p;
  reduced.steps = checked_steps(p.steps);
  const Gait gait(robot, reduced);
  const double t_ds = p.double_support_ratio * p.step_period, t_ss = p.step_period - t_ds;
  const double shift = (p.steps - reduced.steps) * p.step_period;  // of the last step and the final stance
  JointCommands c;
  std::string why;
  auto fails = [&](double t) { return !solve(robot, gait.at(t), c, &why); };
  auto report = [&](double t) {
    const double real_t = t >= gait.step_start(reduced.steps - 1) ? t + shift : t;
    return Failure{real_t, why};
  };
  if (fails(0.0)) return report(0.0);
  for (int k = 0; k < reduced.steps; ++k) {
    const double t0 = gait.step_start(k);
    for (int i = 0; i <= kSamplesPerPhase; ++i) {
      const double f = static_cast<double>(i) / kSamplesPerPhase;
      if (fails(t0 + f * t_ds)) return report(t0 + f * t_ds);
      if (fails(t0 + t_ds + f * t_ss)) return report(t0 + t_ds + f * t_ss);
    }
  }
  const double t_end = gait.step_start(reduced.steps);
  for (int i = 0; i <= kSamplesPerPhase; ++i) {
    const double t = t_end + (gait.walk_end() - t_end) * i / kSamplesPerPhase;
    if (fails(t)) return report(t);
  }
  return std::nullopt;
}

bool can_stand(const kin::RobotModel& robot, GaitParameters p, double hip_height, std::string* why = nullptr) {
  p.hip_height = hip_height;
  JointCommands c;
  return solve(robot, Gait(robot, p).at(-1.0), c, why);  // any t before the walk: the stance
}

// The edge between ok and not ok, from ok(good) and !ok(bad) (feasibility assumed monotone in
// between), to kBisectTol; returns the feasible side.
template <class Ok>
double bisect(double good, double bad, Ok ok) {
  while (std::abs(bad - good) > kBisectTol) {
    const double mid = 0.5 * (good + bad);
    (ok(mid) ? good : bad) = mid;
  }
  return good;
}

// A reported limit, rounded to 0.1 mm towards the feasible side.
double round_down(double x) { return std::floor(x * 1e4) / 1e4; }
double round_up(double x) { return std::ceil(x * 1e4) / 1e4; }

// The interval of x where ok(x), nearest to `near`: scanned on the grid kScanStep, 2 kScanStep, ...
// up to `top`, its edges refined by bisection. False if ok nowhere on the grid.
template <class Ok>
bool feasible_interval(double near, double top, Ok ok, double& lo, double& hi) {
  std::vector<char> feasible;
  for (int i = 0; (i + 1) * kScanStep <= top + kScanStep; ++i) feasible.push_back(ok((i + 1) * kScanStep));
  int best = -1;
  for (int i = 0; i < static_cast<int>(feasible.size()); ++i) {
    if (feasible[i] && (best < 0 || std::abs((i + 1) * kScanStep - near) < std::abs((best + 1) * kScanStep - near))) {
      best = i;
    }
  }
  if (best < 0) return false;
  int first = best, last = best;
  while (first > 0 && feasible[first - 1]) --first;
  while (last + 1 < static_cast<int>(feasible.size()) && feasible[last + 1]) ++last;
  lo = bisect((first + 1) * kScanStep, first * kScanStep, ok);
  hi = bisect((last + 1) * kScanStep, (last + 2) * kScanStep, ok);
  return true;
}

Problem blame_hip_height(const kin::RobotModel& robot, const GaitParameters& p, const std::string& why) {
  // Feasible heights form an interval (too high: out of reach; too low: the knee folds past its
  // limit). Report the one of this walk nearest to the given height, else the standing one.
  double top = 0;
  for (const kin::DHRow& row : robot.leg(Leg::Left).dh) top += std::abs(row.a);
  const std::string head = format("the robot cannot stand with its waist %.6g m above the ground (%s)",
                                  p.hip_height, why.c_str());
  double lo = 0, hi = 0;
  auto walks = [&](double h) {
    GaitParameters q = p;
    q.hip_height = h;
    return !first_failure(robot, q);
  };
  if (feasible_interval(p.hip_height, top, walks, lo, hi)) {
    return infeasible("hip_height", p.hip_height, "m",
                      head + format("; this walk is feasible with hip_height from %.4f to %.4f m", round_up(lo),
                                    round_down(hi)));
  }
  auto stands = [&](double h) { return can_stand(robot, p, h); };
  if (feasible_interval(p.hip_height, top, stands, lo, hi)) {
    return infeasible("hip_height", p.hip_height, "m",
                      head + format("; it stands with hip_height from %.4f to %.4f m, but no hip height lets it "
                                    "walk steps of step_length = %.6g m and step_height = %.6g m",
                                    round_up(lo), round_down(hi), p.step_length, p.step_height));
  }
  return infeasible("hip_height", p.hip_height, "m", head + "; no hip height lets it stand: check the robot's DH table");
}

// The FK of the balanced commands must still reach the turned targets with flat soles.
std::optional<Problem> check_balance(const kin::RobotModel& robot, const GaitParameters& p) {
  JointCommands nominal;
  if (!solve(robot, Gait(robot, p).at(-1.0), nominal)) return std::nullopt;  // reported elsewhere
  const JointCommands balanced = with_balance(robot, nominal, kBalanceProbe);
  for (Leg leg : {Leg::Left, Leg::Right}) {
    const int i = static_cast<int>(leg);
    const kin::Mat4 fk = kin::foot_to_waist(robot, leg, balanced.q[i]);
    const double position_error = (fk.topRightCorner<3, 1>() - balanced.foot[i]).norm();
    const double flatness_error = (fk.topLeftCorner<3, 3>() - kin::Mat3::Identity()).cwiseAbs().maxCoeff();
    if (!(position_error < kCheckTol) || !(flatness_error < kCheckTol)) {
      const std::string name = std::string("robot.") + kin::leg_name(leg) + ".dh";
      return Problem{name, format("infeasible parameter %s: with this DH table, adding the balance input M to "
                                  "hip_roll and %+g M to ankle_roll does not keep the %s sole parallel to the ground "
                                  "(at M = %g rad: orientation error %.3g, position error %.3g m)",
                                  name.c_str(), ankle_roll_balance_sign(robot.leg(leg)), kin::leg_name(leg),
                                  kBalanceProbe, flatness_error, position_error)};
    }
  }
  return std::nullopt;
}

}  // namespace

std::vector<Problem> check_parameters(const kin::RobotModel& robot, const GaitParameters& p) {
  std::vector<Problem> problems;
  auto require = [&](bool ok, const char* name, double value, const char* unit, const char* rule) {
    if (!ok) problems.push_back(infeasible(name, value, unit, std::isfinite(value) ? rule : "must be finite"));
  };
  auto finite = [](double v) { return std::isfinite(v); };
  require(finite(p.step_length) && p.step_length >= 0, "step_length", p.step_length, "m",
          "must be >= 0 m (the gait walks forwards; 0 steps in place)");
  require(finite(p.step_height) && p.step_height > 0, "step_height", p.step_height, "m",
          "must be > 0 m (the swing foot must leave the ground)");
  require(finite(p.step_period) && p.step_period > 0, "step_period", p.step_period, "s", "must be > 0 s");
  require(finite(p.double_support_ratio) && p.double_support_ratio > 0 && p.double_support_ratio < 1,
          "double_support_ratio", p.double_support_ratio, "",
          "must be > 0 (the weight moves between the feet in double support, never in a jump) and < 1 (every "
          "step needs a single support to swing in)");
  require(p.steps >= 1, "steps", p.steps, "", "must be >= 1");
  require(finite(p.hip_height) && p.hip_height > 0, "hip_height", p.hip_height, "m",
          "must be > 0 m (the waist above the ground)");
  require(finite(p.start_delay) && p.start_delay >= 0, "start_delay", p.start_delay, "s", "must be >= 0 s");
  require(finite(p.balance_ramp_time) && p.balance_ramp_time >= 0, "balance_ramp_time", p.balance_ramp_time, "s",
          "must be >= 0 s (0 applies the balance input at once)");
  if (!problems.empty()) return problems;

  const std::optional<Failure> failure = first_failure(robot, p);
  if (!failure) {
    if (auto balance = check_balance(robot, p)) problems.push_back(*balance);
    return problems;
  }
  const std::string where = format("at t = %.4g s %s", failure->t, failure->why.c_str());
  std::string stand_why;
  if (!can_stand(robot, p, p.hip_height, &stand_why)) {
    problems.push_back(blame_hip_height(robot, p, stand_why));
    return problems;
  }
  GaitParameters in_place = p;
  in_place.step_length = 0;
  if (first_failure(robot, in_place)) {
    // Too high even in place. The limit: with this step length if a tiny lift walks, else in place.
    auto walks_with = [&](GaitParameters q) {
      return [&robot, q](double h) mutable {
        q.step_height = h;
        return !first_failure(robot, q);
      };
    };
    const bool with_length = walks_with(p)(kBisectTol);
    const double limit = bisect(kBisectTol, p.step_height, walks_with(with_length ? p : in_place));
    problems.push_back(infeasible(
        "step_height", p.step_height, "m",
        format("the swing foot cannot rise this high with hip_height = %.6g m (%s); the largest feasible "
               "step_height there is %.4f m %s",
               p.hip_height, where.c_str(), round_down(limit),
               with_length ? format("with step_length = %.6g m", p.step_length).c_str() : "stepping in place")));
    return problems;
  }
  const double limit = bisect(0, p.step_length, [&](double l) {
    GaitParameters q = p;
    q.step_length = l;
    return !first_failure(robot, q);
  });
  problems.push_back(infeasible("step_length", p.step_length, "m",
                                format("the step is beyond the leg's reach with hip_height = %.6g m and step_height "
                                       "= %.6g m (%s); the largest feasible step_length there is %.4f m",
                                       p.hip_height, p.step_height, where.c_str(), round_down(limit))));
  return problems;
}

}  // namespace dany::gait
