// The balance input M as the gait applies it: a sampled controller (the fuzzy, every 20 ms) sends
// a staircase, and each of its steps, passed on at once, is a step of the roll servos' goals and so
// a jump of their acceleration and of the ZMP (docs/servo.md). With a ramp time T > 0 the gait
// instead moves the applied M from where it is to each new value linearly over T (a first-order
// hold when T is the controller's sample time: the applied M is continuous and reaches each value
// as the next one arrives, one sample late). T = 0 applies M at once.
#pragma once

namespace dany::gait {

class BalanceRamp {
 public:
  explicit BalanceRamp(double ramp_time = 0) : ramp_time_(ramp_time) {}

  // Applies m at once from now on (the initial input: there is nothing to ramp from).
  void reset(double m) { from_ = to_ = m; }

  // The input is `m` [rad] at time t [s] (non-decreasing between calls): a new value starts a
  // ramp from the M applied at t.
  void set(double t, double m) {
    if (m != to_) {
      from_ = value(t);
      to_ = m;
      since_ = t;
    }
  }

  // The applied M at time t for the latest input `m`.
  double at(double t, double m) {
    set(t, m);
    return value(t);
  }

 private:
  double value(double t) const {
    if (!(ramp_time_ > 0) || t >= since_ + ramp_time_) return to_;
    return from_ + (to_ - from_) * ((t - since_) / ramp_time_);
  }

  double ramp_time_;
  double from_ = 0, to_ = 0, since_ = 0;
};

}  // namespace dany::gait
