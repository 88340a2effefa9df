// Timing of the gait core: one communication step of the gait FMU (the nominal gait at a time,
// the IK of both feet, the balance offset) and the feasibility check run at initialisation; then
// the FMU's step at walk_preview's 1 ms in either mode, the preview mode (PreviewGait: the plan
// advanced, the waist placed on it) next to the default one, and the preview plan's set-up.
// Reports only; it asserts nothing (timings depend on the machine).
#include "bench_timing.hpp"
#include "dany/default_robot.hpp"
#include "dany/gait.hpp"
#include "dany/gait_preview.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

using namespace dany::bench;
namespace g = dany::gait;
namespace k = dany::kinematics;

namespace {

constexpr double kStep = 0.001;  // s: the scenarios' communication step
constexpr double kStop = 12.5;   // s: walk_preview's stop (the plan is at rest from 12.1 s)

// What fmus/gait does per fmi2DoStep + output read, besides copying: the gait at t and the IK of
// both feet (step(t, state, q), seeded by the previous command), the CoM of the commands over the
// ground, the balance offset. Nanoseconds per 1 ms step over the whole walk, 0.001 .. kStop s in
// order (the preview plan only moves forward), best of kRepeats, each from a fresh start (make());
// the start itself is not timed. *failures counts the steps whose gait or IK failed.
template <class Make, class Step>
double walk_ns(const k::RobotModel& robot, const std::vector<double>& balance, Make&& make, Step&& step,
               int* failures) {
  const int steps = static_cast<int>(std::lround(kStop / kStep));
  double best = 1e300;
  *failures = 0;
  for (int r = 0; r < kRepeats; ++r) {
    auto gait = make();
    g::GaitState state;
    g::JointCommands q;
    step(gait, 0.0, state, q);  // the state at initialisation (advance_to(0))
    int failed = 0;
    double acc = 0;
    const auto start = std::chrono::steady_clock::now();
    for (int i = 1; i <= steps; ++i) {
      failed += step(gait, i * kStep, state, q) ? 0 : 1;
      const k::Vec3 com = k::Vec3(state.waist_x, state.waist_y, 0) + k::center_of_mass(robot, q.q[0], q.q[1]);
      const g::JointCommands out = g::with_balance(robot, q, balance[i % kSamples]);
      acc += out.q[0].sum() + out.q[1].sum() + com.y();
    }
    const auto stop = std::chrono::steady_clock::now();
    g_sink = acc;
    *failures = std::max(*failures, failed);
    best = std::min(best, std::chrono::duration<double, std::nano>(stop - start).count() / steps);
  }
  return best;
}

}  // namespace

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

  // Both modes on walk_preview's gait (the default parameters: 10 steps of 1 s, 20 % double
  // support) and the preview plan at its defaults (1.6 s horizon at 5 ms, Qe = 1, R = 1e-6).
  const g::PreviewParameters preview;
  std::printf("gait modes at a %.0f ms step: best of %d walks of %.1f s (%ld steps), %s\n", kStep * 1e3, kRepeats,
              kStop, std::lround(kStop / kStep), "the whole walk in order, each from a fresh start");
  int default_failures = 0, preview_failures = 0;
  const double default_ns = walk_ns(
      robot, balance, [&] { return g::Gait(robot, params); },
      [&](const g::Gait& gait, double t, g::GaitState& state, g::JointCommands& q) {
        state = gait.at(t);
        return g::solve(robot, state, q);
      },
      &default_failures);
  const double preview_ns = walk_ns(
      robot, balance, [&] { return g::PreviewGait(robot, params, preview); },
      [&](g::PreviewGait& plan, double t, g::GaitState& state, g::JointCommands& q) { return plan.at(t, state, q); },
      &preview_failures);
  report("gait_step_1ms", "default mode: Gait::at() + solve() + CoM + with_balance(), 1 ms steps in order",
         default_ns, 5000);
  const double ratio = preview_ns / default_ns;
  std::printf("%-24s %9.1f ns/call  (%.2fx the default mode's %.1f ns)  %s\n", "gait_preview_step_1ms", preview_ns,
              ratio, default_ns, "preview mode: PreviewGait::at() (plan, waist placement, IK) + CoM + with_balance()");
  std::printf("BENCH name=gait_preview_step_1ms ns_per_call=%.1f default_ns=%.1f ratio=%.2f\n", preview_ns,
              default_ns, ratio);
  report("gait_preview_init", "PreviewGait construction (gains, settling time, start-up run to t = 0)",
         time_ns([&](int) { return g::PreviewGait(robot, params, preview).com_height(); }, 5, 1));
  if (default_failures + preview_failures != 0)
    std::printf("WARNING: %d default-mode and %d preview-mode steps failed (gait or IK)\n", default_failures,
                preview_failures);
  return 0;
}
