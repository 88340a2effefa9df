#include "dany/force_sensors.hpp"

#include <algorithm>
#include <cmath>

namespace dany::robot {

namespace {

constexpr int kLeft = static_cast<int>(kinematics::Leg::Left);
constexpr int kRight = static_cast<int>(kinematics::Leg::Right);

// Share of the coordinate range at the high end, clamped to [0, 1].
double share(double lo, double hi, double value) { return std::clamp((value - lo) / (hi - lo), 0.0, 1.0); }

// The interval of lambda in [lo, hi] with lo_a <= value - lambda * d <= hi_a.
void restrict_share(double value, double d, double lo_a, double hi_a, double& lo, double& hi) {
  if (d == 0) return;  // this coordinate does not move with lambda (value is within [lo_a, hi_a])
  double a = (value - hi_a) / d, b = (value - lo_a) / d;
  if (d < 0) std::swap(a, b);
  lo = std::max(lo, a);
  hi = std::min(hi, b);
}

}  // namespace

SoleReadings split_on_sole(const Sole& sole, double f, const Vec2& cop) {
  const double front = share(sole.x_min, sole.x_max, cop.x());
  const double left = share(sole.y_min, sole.y_max, cop.y());
  SoleReadings r;
  r[FrontLeft] = f * front * left;
  r[FrontRight] = f * front * (1 - left);
  r[RearLeft] = f * (1 - front) * left;
  r[RearRight] = f * (1 - front) * (1 - left);
  return r;
}

SensorReadings sensor_readings(Support support, const std::array<Sole, 2>& soles, const SupportPolygon& polygon,
                               double f, const Vec2& zmp) {
  SensorReadings out;
  const Vec2 cop = polygon.nearest_point(zmp);
  out.clamped = cop != zmp;
  out.cop = cop;
  if (!(f > 0)) return out;  // no load: every reading is 0
  if (support != Support::Both) {
    const int leg = support == Support::Left ? kLeft : kRight;
    out.sole[leg] = split_on_sole(soles[leg], f, cop);
    out.right_share = leg == kRight ? 1 : 0;
    return out;
  }
  // The right sole is the left one moved by d, so the hull is {left sole + lambda d, lambda in [0, 1]}.
  const Sole& l = soles[kLeft];
  const Vec2 d = soles[kRight].center() - l.center();
  const double d2 = d.squaredNorm();
  double lambda = 0.5;
  if (d2 > 0) {
    double lo = 0, hi = 1;
    restrict_share(cop.x(), d.x(), l.x_min, l.x_max, lo, hi);
    restrict_share(cop.y(), d.y(), l.y_min, l.y_max, lo, hi);
    if (lo > hi) lo = hi = 0.5 * (lo + hi);  // a boundary point, lost to rounding
    lambda = std::clamp((cop - l.center()).dot(d) / d2, lo, hi);
  }
  const Vec2 cop_left = cop - lambda * d;
  out.sole[kLeft] = split_on_sole(l, (1 - lambda) * f, cop_left);
  out.sole[kRight] = split_on_sole(soles[kRight], lambda * f, cop_left + d);
  out.right_share = lambda;
  return out;
}

double GaussianNoise::operator()(double std_dev) {
  if (has_spare_) {
    has_spare_ = false;
    return std_dev * spare_;
  }
  constexpr double kScale = 1.0 / 9007199254740992.0;  // 2^-53
  const double u1 = ((engine_() >> 11) + 1.0) * kScale;  // (0, 1]: log(u1) is finite
  const double u2 = (engine_() >> 11) * kScale;          // [0, 1)
  const double r = std::sqrt(-2 * std::log(u1));
  constexpr double kTwoPi = 6.283185307179586477;
  const double a = kTwoPi * u2;
  spare_ = r * std::sin(a);
  has_spare_ = true;
  return std_dev * r * std::cos(a);
}

}  // namespace dany::robot
