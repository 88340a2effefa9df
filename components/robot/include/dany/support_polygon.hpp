// The soles and the support polygon of the virtual robot, in the ground plane of the world frame
// (x forward, y left). docs/robot.md.
//
// A sole is the axis-aligned rectangle origin + [-heel, +toe] x [-half_width, +half_width] about
// its foot frame origin's ground projection (the foot's tilt and yaw are not applied: the soles
// of the walk are flat and never yaw). The support polygon is that rectangle in single support
// and the convex hull of both rectangles in double support.
#pragma once

#include "dany/kinematics.hpp"

#include <Eigen/Core>

#include <array>

namespace dany::robot {

using Vec2 = Eigen::Vector2d;

// Sensor corners of a sole, in the order of the FMU's sensor.<leg>.<corner> outputs.
enum Corner { FrontLeft = 0, FrontRight = 1, RearLeft = 2, RearRight = 3 };
constexpr int kCorners = 4;
const char* corner_name(int corner);  // "front_left", "front_right", "rear_left", "rear_right"

struct Sole {
  Vec2 origin = Vec2::Zero();  // the foot frame origin's ground projection [m]
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // [m]
  Vec2 corner(int c) const;
  Vec2 center() const { return {0.5 * (x_min + x_max), 0.5 * (y_min + y_max)}; }
};

Sole sole_at(const kinematics::Foot& foot, const Vec2& origin);

// A convex polygon with counter-clockwise vertices.
class SupportPolygon {
 public:
  static SupportPolygon of(const Sole& sole);
  static SupportPolygon of(const Sole& a, const Sole& b);  // convex hull of both

  double x_min() const { return x_min_; }
  double x_max() const { return x_max_; }
  double y_min() const { return y_min_; }
  double y_max() const { return y_max_; }
  int size() const { return n_; }
  const Vec2& vertex(int i) const { return v_[i]; }

  // Distance from p to the nearest edge: > 0 inside, 0 on the boundary, < 0 outside.
  double signed_distance(const Vec2& p) const;
  // p itself inside, else the nearest boundary point.
  Vec2 nearest_point(const Vec2& p) const;

 private:
  void finish();  // bounds and edge normals from the vertices
  std::array<Vec2, 8> v_{};
  std::array<Vec2, 8> normal_{};  // outward unit normal of edge v_[i] -> v_[i+1]
  int n_ = 0;
  double x_min_ = 0, x_max_ = 0, y_min_ = 0, y_max_ = 0;
};

}  // namespace dany::robot
