// The smooth unit profiles of the gait (docs/gait.md, "Profiles"). Each takes u in units of its
// interval and is flat outside [0, 1].
#pragma once

#include <algorithm>

namespace dany::gait::profile {

// Quintic smoothstep S(u) = 10u^3 - 15u^4 + 6u^5: S(0) = 0, S(1) = 1, with zero first and second
// derivatives at both ends.
inline double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

// Swing-height bump B(u) = 64 u^3 (1 - u)^3: 0 at both ends with zero first and second
// derivatives there, maximum B(1/2) = 1.
inline double bump(double u) {
  if (!(u > 0.0 && u < 1.0)) return 0.0;
  const double w = u * (1.0 - u);
  return 64.0 * w * w * w;
}

// The integral of smoothstep from 0 to u: 0 for u <= 0, u^4 (5/2 - 3u + u^2) on [0, 1], u - 1/2
// beyond. Distance covered by a velocity ramp from 0 to 1.
inline double ramp_integral(double u) {
  if (!(u > 0.0)) return 0.0;
  if (u >= 1.0) return u - 0.5;
  return u * u * u * u * (2.5 + u * (-3.0 + u));
}

}  // namespace dany::gait::profile
