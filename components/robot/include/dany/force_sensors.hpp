// The foot force sensor model: four vertical force sensors per sole, at its corners, whose
// readings reproduce a given vertical force and centre of pressure (the ZMP). docs/robot.md.
//
// Single support: the sole carries all of F; a bilinear split over its corners puts the readings'
// CoP exactly at the ZMP. Double support: F is split between the soles along the line between
// their centres (lambda = share of the right sole), each sole's CoP being the ZMP shifted back
// along that line, lambda clamped to what both soles can carry; then the bilinear split on each.
// A ZMP outside the support polygon cannot be reproduced by forces >= 0: the readings reproduce
// the polygon's nearest point instead (reported as clamped).
#pragma once

#include "dany/support_polygon.hpp"

#include <array>
#include <cstdint>
#include <random>

namespace dany::robot {

using SoleReadings = std::array<double, kCorners>;  // [N], indexed by Corner

// Which soles carry the weight: both (double support) or one.
enum class Support { Both, Left, Right };

struct SensorReadings {
  std::array<SoleReadings, 2> sole{};  // indexed by kinematics::Leg
  Vec2 cop = Vec2::Zero();             // the readings' centre of pressure [m]
  double right_share = 0;              // lambda: the right sole's share of the force
  bool clamped = false;                // the ZMP was outside the polygon: cop is its nearest point
};

// Bilinear split of force f over the sole's corners with the centre of pressure cop (clamped to
// the sole): sum = f, CoP = cop.
SoleReadings split_on_sole(const Sole& sole, double f, const Vec2& cop);

// The readings of both soles for the vertical force f (<= 0: all zero) at the ZMP.
SensorReadings sensor_readings(Support support, const std::array<Sole, 2>& soles, const SupportPolygon& polygon,
                               double f, const Vec2& zmp);

// Seeded Gaussian noise N(0, std^2): Box-Muller on std::mt19937_64 (both fully specified by the
// standard, unlike std::normal_distribution, so a seed gives the same sequence everywhere).
class GaussianNoise {
 public:
  explicit GaussianNoise(std::uint64_t seed = 0) : engine_(seed) {}
  double operator()(double std_dev);

 private:
  std::mt19937_64 engine_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace dany::robot
