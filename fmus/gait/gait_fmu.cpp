// The gait FMU: the walking pattern of the Dany walker (components/gait) as joint commands for
// the servos. Its clock is the time since the start of the simulation. Each step computes the
// nominal gait at the new time and its inverse kinematics; the balance input M (from the fuzzy
// controller) is added to the roll joints when the outputs are read, so the commands follow M
// within the same communication point (direct feedthrough M -> the four roll commands only; the
// foot targets are the pre-balance ones). docs/gait.md documents every variable.
#include "dany/default_robot.hpp"
#include "dany/fmu/model.hpp"
#include "dany/gait.hpp"
#include "robot_parameters.hpp"

#include <array>
#include <string>
#include <vector>

namespace {

using namespace dany::fmu;
namespace g = dany::gait;
namespace k = dany::kinematics;

constexpr k::Leg kLegs[] = {k::Leg::Left, k::Leg::Right};
constexpr const char* kAxes[] = {"x", "y", "z"};
constexpr const char* kBalanceInput = "balance.M";

int index(k::Leg leg) { return static_cast<int>(leg); }

class GaitModel : public Model {
 public:
  void declare(VariableTable& t) override {
    t.parameter("step_length", p_.step_length).unit("m")
        .description("how far ahead of the support foot the swing foot lands");
    t.parameter("step_height", p_.step_height).unit("m").description("apex of the swing sole above the ground");
    t.parameter("step_period", p_.step_period).unit("s").description("duration of one step (double + single support)");
    t.parameter("double_support_ratio", p_.double_support_ratio)
        .description("share of each step spent in double support, in (0, 1)");
    t.parameter("steps", p_.steps).description("number of steps (the first one swings the right foot)");
    t.parameter("hip_height", p_.hip_height).unit("m").description("height of the waist-frame origin above the ground");
    t.parameter("start_delay", p_.start_delay).unit("s").description("standing time before the first step");
    t.parameter("terminate_when_done", terminate_when_done_)
        .description("end the simulation (fmi2Discard + terminated) once the walk is done");

    t.input(kBalanceInput, balance_m_).unit("rad")
        .description("lateral balance angle from the ZMP controller, added to hip_roll and ankle_roll of both legs");

    for (k::Leg leg : kLegs) {
      const std::string p = std::string("cmd.") + k::leg_name(leg) + ".";
      for (int j = 0; j < k::kJoints; ++j) {
        const bool roll = j == k::HipRoll || j == k::AnkleRoll;
        t.output(p + k::joint_name(j), commands_.q[index(leg)](j)).unit("rad")
            .depends_on(roll ? std::vector<std::string>{kBalanceInput} : std::vector<std::string>{})
            .description(std::string(k::joint_name(j)) + " joint command");
      }
    }
    for (k::Leg leg : kLegs) {
      for (int i = 0; i < 3; ++i) {
        t.output(std::string("target.") + k::leg_name(leg) + "." + kAxes[i], targets_[index(leg)](i)).unit("m")
            .depends_on({})
            .description(std::string(k::leg_name(leg)) + " foot target before the balance offset (foot-frame origin, on "
                         "the sole), " + kAxes[i] + " in the waist frame");
      }
    }
    t.output("phase", phase_).depends_on({}).description("0 double support, 1 left support, 2 right support");
    t.output("support_leg", support_leg_).depends_on({})
        .description("1 left, 2 right; in double support the leg that landed last");
    t.output("step_index", step_index_).depends_on({})
        .description("the step in progress, from 0; 0 before the walk, steps after it");
    t.output("zmp_ref.x", zmp_ref_.x()).unit("m").depends_on({})
        .description("centre of the current support polygon, x in the waist frame of the unswayed robot");
    t.output("zmp_ref.y", zmp_ref_.y()).unit("m").depends_on({})
        .description("centre of the current support polygon, y in the waist frame of the unswayed robot");
    t.output("waist.x", waist_x_).unit("m").depends_on({})
        .description("forward travel of the waist over the ground since the start");
    t.output("done", done_).depends_on({}).description("the walk is over and the robot stands still");
    declare_robot_parameters(t, robot_);
    t.default_experiment({0, 11, 1e-3, 0});
  }

  Status initialize(Logger& log) override {
    if (!validate_robot_parameters(robot_, log)) return Status::Error;
    const std::vector<g::Problem> problems = g::check_parameters(robot_, p_);
    for (const g::Problem& problem : problems) log.error(problem.message);
    if (!problems.empty()) return Status::Error;
    gait_ = g::Gait(robot_, p_);
    initialized_ = true;
    return advance_to(0.0, log);
  }

  void evaluate() override {
    if (!initialized_) preview_start();
    commands_ = g::with_balance(robot_, nominal_, balance_m_);
    targets_ = state_.foot;
    phase_ = static_cast<int>(state_.phase);
    support_leg_ = index(state_.support_leg) + 1;
    step_index_ = state_.step_index;
    zmp_ref_ = state_.zmp_ref;
    waist_x_ = state_.waist_x;
    done_ = state_.done;
  }

  Status do_step(double t, double h, Logger& log) override {
    if (!started_) {
      start_time_ = t;
      started_ = true;
    }
    const Status s = advance_to(t + h - start_time_, log);
    if (s == Status::OK && terminate_when_done_ && state_.done) return Status::Terminate;
    return s;
  }

 private:
  // The nominal gait and its IK at gait time t (time since the start).
  Status advance_to(double t, Logger& log) {
    state_ = gait_.at(t);
    std::string why;
    if (!g::solve(robot_, state_, nominal_, &why)) {
      log.error(cat("gait: at t = ", t, " s after the start ", why));
      return Status::Error;
    }
    return Status::OK;
  }

  // In initialization mode (before initialize() has checked the parameters) the outputs already
  // show the standing start of the current parameters, so that a master propagating initial
  // values then (e.g. into a servo model that starts at rest at its first command) sees them. Where
  // those parameters cannot stand, the commands stay 0; initialize() reports why.
  void preview_start() {
    const g::GaitState start = g::Gait(robot_, p_).at(0.0);
    g::JointCommands q;
    if (g::solve(robot_, start, q) && q.q[0].allFinite() && q.q[1].allFinite()) {
      state_ = start;
      nominal_ = q;
    }
  }

  // Parameters and input
  g::GaitParameters p_;
  bool terminate_when_done_ = false;
  double balance_m_ = 0;
  k::RobotModel robot_ = k::default_robot();
  // State
  bool initialized_ = false;
  g::Gait gait_;
  bool started_ = false;
  double start_time_ = 0;
  g::GaitState state_;
  g::JointCommands nominal_;
  // Outputs
  g::JointCommands commands_;  // its foot member is unused: the targets are the pre-balance ones
  std::array<k::Vec3, 2> targets_{k::Vec3::Zero(), k::Vec3::Zero()};
  int phase_ = 0, support_leg_ = 1, step_index_ = 0;
  g::Vec2 zmp_ref_ = g::Vec2::Zero();
  double waist_x_ = 0;
  bool done_ = false;
};

}  // namespace

DANY_FMU(GaitModel, "gait", "Walking pattern of the Dany walker: joint commands from foot trajectories by inverse kinematics")
