// Timing of the virtual robot core: one FMU step (FK of both legs, the world pose, 11 bodies'
// backward differences, the ZMP, the support polygon and the sensor split), in single and in
// double support, next to the FK of both legs alone. Reports only; it asserts nothing.
#include "bench_timing.hpp"
#include "dany/default_robot.hpp"
#include "dany/virtual_robot.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

using namespace dany::bench;
namespace k = dany::kinematics;
namespace r = dany::robot;

int main() {
  constexpr double kPi = 3.14159265358979323846;
  const k::RobotModel robot = k::default_robot();
  // Joint samples of a crouching, swaying stance with flat soles; kSamples distinct inputs.
  std::vector<r::Inputs> inputs(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    const double t = 1e-3 * i;
    const double knee = -0.6 + 0.2 * std::sin(2 * kPi * 2 * t), roll = 0.1 * std::sin(2 * kPi * t);
    for (int leg = 0; leg < 2; ++leg) inputs[i].q[leg] << roll, -knee / 2, knee, -knee / 2, roll;
  }
  std::printf("robot bench: best of %d repeats, %d distinct postures, 1 ms steps\n", kRepeats, kSamples);
  for (int phase : {r::DoubleSupport, r::LeftSupport}) {
    r::VirtualRobot model(robot, r::Parameters{});
    for (r::Inputs& in : inputs) in.phase = phase;
    model.start(inputs[0]);
    report(phase == r::DoubleSupport ? "robot_step_double" : "robot_step_single",
           phase == r::DoubleSupport ? "VirtualRobot::step, double support (convex hull of both soles)"
                                     : "VirtualRobot::step, single support",
           time_ns([&](int i) {
             model.step(inputs[i], 1e-3);
             return model.outputs().zmp.x() + model.outputs().sensors.sole[0][0];
           }),
           3000);
  }
  report("robot_fk_both_legs", "leg_frames() of both legs (part of a step)", time_ns([&](int i) {
           const k::LegFrames a = k::leg_frames(robot, k::Leg::Left, inputs[i].q[0]);
           const k::LegFrames b = k::leg_frames(robot, k::Leg::Right, inputs[i].q[1]);
           return a.foot(0, 3) + b.foot(2, 3);
         }));
  return 0;
}
