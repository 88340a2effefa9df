// Timing of the kinematics core's hot paths. Prints a human-readable line and one machine-readable
// line per metric:  BENCH name=<metric> ns_per_call=<x> [target_ns=<y>]
// Reports only; it asserts nothing (timings depend on the machine).
#include "bench_timing.hpp"
#include "dany/default_robot.hpp"
#include "dany/kinematics.hpp"

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

using namespace dany::kinematics;
using namespace dany::bench;

namespace {

double uniform(std::mt19937& rng, const JointLimit& lim) {
  return std::uniform_real_distribution<double>(lim.min, lim.max)(rng);
}

std::vector<JointVector> random_joints(const RobotModel& robot, Leg leg, std::mt19937& rng) {
  std::vector<JointVector> out(kSamples);
  for (JointVector& q : out) {
    for (int j = 0; j < kJoints; ++j) q[j] = uniform(rng, robot.leg(leg).limits[j]);
  }
  return out;
}

bool within_limits(const LegModel& m, const JointVector& q) {
  for (int j = 0; j < kJoints; ++j) {
    if (q[j] < m.limits[j].min || q[j] > m.limits[j].max) return false;
  }
  return true;
}

// Reachable IK targets: FK of knee-forward joint sets (the IK's branch) with the sole kept parallel to
// the ground, drawn until the dependent ankle angles are within their limits too.
std::vector<Vec3> reachable_targets(const RobotModel& robot, Leg leg, std::mt19937& rng) {
  const LegModel& m = robot.leg(leg);
  std::vector<Vec3> out;
  while (out.size() < static_cast<std::size_t>(kSamples)) {
    JointVector q;
    q[HipRoll] = uniform(rng, m.limits[HipRoll]);
    q[HipPitch] = uniform(rng, m.limits[HipPitch]);
    q[Knee] = uniform(rng, JointLimit{m.limits[Knee].min, std::min(0.0, m.limits[Knee].max)});
    q[AnklePitch] = -(q[HipPitch] + q[Knee]);
    q[AnkleRoll] = q[HipRoll];
    if (within_limits(m, q)) out.push_back(foot_to_waist(robot, leg, q).topRightCorner<3, 1>());
  }
  return out;
}

}  // namespace

int main() {
  const RobotModel robot = default_robot();
  std::mt19937 rng(20240611);
  const std::vector<JointVector> ql = random_joints(robot, Leg::Left, rng);
  const std::vector<JointVector> qr = random_joints(robot, Leg::Right, rng);
  const std::vector<Vec3> targets = reachable_targets(robot, Leg::Left, rng);
  int ik_failures = 0;
  for (const Vec3& t : targets) ik_failures += inverse_kinematics(robot, Leg::Left, t).ok() ? 0 : 1;

  std::printf("kinematics bench: %d calls x %d repeats, best repeat, %d distinct inputs\n", kCalls, kRepeats,
              kSamples);
  report("fk_both_legs", "leg_frames() of both legs (all frames, foot pose and joint points)", time_ns([&](int i) {
           const LegFrames l = leg_frames(robot, Leg::Left, ql[i]);
           const LegFrames r = leg_frames(robot, Leg::Right, qr[i]);
           return l.foot.sum() + r.foot.sum() + l.frames[3](0, 3) + r.frames[3](0, 3);
         }),
         1000);
  report("fk_pose_points_both", "foot_to_waist() + leg_points() of both legs", time_ns([&](int i) {
           const Mat4 fl = foot_to_waist(robot, Leg::Left, ql[i]);
           const Mat4 fr = foot_to_waist(robot, Leg::Right, qr[i]);
           const LegPoints pl = leg_points(robot, Leg::Left, ql[i]);
           const LegPoints pr = leg_points(robot, Leg::Right, qr[i]);
           return fl.sum() + fr.sum() + (pl.hip + pl.knee + pl.ankle + pr.hip + pr.knee + pr.ankle).sum();
         }));
  report("ik_one_leg", "inverse_kinematics() of one leg, incl. its FK self-check", time_ns([&](int i) {
           const IkResult r = inverse_kinematics(robot, Leg::Left, targets[i]);
           return r.q.sum() + static_cast<double>(r.status);
         }));
  report("center_of_mass", "center_of_mass() of the whole robot", time_ns([&](int i) {
           return center_of_mass(robot, ql[i], qr[i]).sum();
         }));
  if (ik_failures != 0) std::printf("WARNING: %d of %d reachable IK targets failed\n", ik_failures, kSamples);
  return 0;
}
