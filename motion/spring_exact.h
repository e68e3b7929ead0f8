#pragma once
// A critically damped spring toward `goal` in double precision, Holden's
// spring_damper_exact: the generators' speed and velocity smoothing (the
// procedural capture's root path, the generated control trajectories). The
// run-time float springs are in control/spring.h.

#include <cmath>

namespace trajaug {

inline void spring_damper_exact(double& x, double& v, double goal, double halflife_s, double dt) {
  const double y = 2.0 * std::log(2.0) / halflife_s;  // half the damping
  const double j0 = x - goal;
  const double j1 = v + j0 * y;
  const double e = std::exp(-y * dt);
  x = e * (j0 + j1 * dt) + goal;
  v = e * (v - j1 * y * dt);
}

}  // namespace trajaug
