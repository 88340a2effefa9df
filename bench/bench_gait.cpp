// Timing of the gait core: one communication step of the gait FMU (the nominal gait at a time,
// the IK of both feet, the balance offset) and the feasibility check run at initialisation.
// Reports only; it asserts nothing (timings depend on the machine).
#include "bench_timing.hpp"
#include "dany/default_robot.hpp"
#include "dany/gait.hpp"

#include <cstdio>
#include <vector>

using namespace dany::bench;
namespace g = dany::gait;

int main() {
  const dany::kinematics::RobotModel robot = dany::kinematics::default_robot();
  const g::GaitParameters params;
  const g::Gait gait(robot, params);
  // Sample times spread over the whole walk, and balance inputs of either sign.
  std::vector<double> times(kSamples), balance(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    times[i] = gait.walk_end() * (i + 0.5) / kSamples;
    balance[i] = 0.05 * ((i % 7) - 3) / 3.0;
  }
  int failures = 0;
  for (double t : times) {
    g::JointCommands c;
    failures += g::solve(robot, gait.at(t), c) ? 0 : 1;
  }

  std::printf("gait bench: best of %d repeats, %d distinct times over the default %.1f s walk\n", kRepeats, kSamples,
              gait.walk_end());
  // The walk scenario's target (>= 20x real time at a 1 ms step with four FMUs) leaves 50 us per
  // step for everything; the gait's own share should be a small part of it.
  report("gait_step", "Gait::at() + solve() (IK of both feet) + with_balance(): one FMU step", time_ns([&](int i) {
           g::JointCommands c;
           g::solve(robot, gait.at(times[i]), c);
           const g::JointCommands out = g::with_balance(robot, c, balance[i]);
           return out.q[0].sum() + out.q[1].sum() + out.foot[0].z();
         }),
         5000);
  report("gait_check_parameters", "check_parameters() of the default walk (fmi2ExitInitializationMode)",
         time_ns([&](int) { return static_cast<double>(g::check_parameters(robot, params).size()); }, 20, 1));
  if (failures != 0) std::printf("WARNING: the IK failed at %d of %d times of the default walk\n", failures, kSamples);
  return 0;
}
