#pragma once
// Ray intersection with the analytic primitives the scene is made of, in the
// primitive's own frame: box (centred, half extents h), finite cylinder (axis z,
// radius r, half length h, with caps), sphere (radius r, centred).
//
// The ray is o + t·d for t > t_min; d need not be unit. The renderer casts
// d = ((u − cx)/fx, (v − cy)/fy, 1) in the camera frame, so t *is* the depth
// (camera z) of the hit — also after a rigid change of frame, which keeps t.
// Only entering hits count: a ray that starts inside a primitive does not hit
// it (the renderer's camera is never inside the scene's solids).

#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace kinegrad {
namespace scene {

struct RayHit {
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // outward unit normal, primitive frame
};

/// Slab test against the box [−h, h]. Normal: the face the ray enters through.
inline bool intersectBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h, double t_min,
                         RayHit& hit) {
  double t_enter = -std::numeric_limits<double>::infinity();
  double t_exit = std::numeric_limits<double>::infinity();
  int axis = -1;
  double sign = 0.0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-300) {
      if (std::abs(o[i]) > h[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double t1 = (-h[i] - o[i]) * inv, t2 = (h[i] - o[i]) * inv;
    double s = -1.0;  // entering through the −h face when d[i] > 0
    if (t1 > t2) {
      std::swap(t1, t2);
      s = 1.0;
    }
    if (t1 > t_enter) {
      t_enter = t1;
      axis = i;
      sign = s;
    }
    if (t2 < t_exit) t_exit = t2;
  }
  if (axis < 0 || t_enter > t_exit || t_enter <= t_min) return false;
  hit.t = t_enter;
  hit.normal = Eigen::Vector3d::Zero();
  hit.normal[axis] = sign;
  return true;
}

/// Ray–sphere of radius r centred at the origin (the nearer root of |o + t d|² = r²).
inline bool intersectSphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double t_min, RayHit& hit) {
  const double a = d.squaredNorm();
  const double b = o.dot(d);
  const double c = o.squaredNorm() - r * r;
  const double disc = b * b - a * c;
  if (disc < 0.0 || a <= 0.0) return false;
  const double t = (-b - std::sqrt(disc)) / a;
  if (t <= t_min) return false;
  hit.t = t;
  hit.normal = (o + t * d) / r;
  return true;
}

/// Ray–finite cylinder x² + y² ≤ r², |z| ≤ h: the side's nearer root and the cap
/// the ray enters through, whichever is nearer.
inline bool intersectCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r, double h, double t_min,
                              RayHit& hit) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-300) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0.0) {
      const double t = (-b - std::sqrt(disc)) / a;
      if (t > t_min && std::abs(o.z() + t * d.z()) <= h) {
        best = t;
        n = Eigen::Vector3d((o.x() + t * d.x()) / r, (o.y() + t * d.y()) / r, 0.0);
      }
    }
  }
  if (std::abs(d.z()) > 1e-300) {
    for (double s : {-1.0, 1.0}) {
      if (s * d.z() >= 0.0) continue;  // leaving through this cap
      const double t = (s * h - o.z()) / d.z();
      if (t <= t_min || t >= best) continue;
      const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
      if (x * x + y * y <= r * r) {
        best = t;
        n = Eigen::Vector3d(0, 0, s);
      }
    }
  }
  if (!(best < std::numeric_limits<double>::infinity())) return false;
  hit.t = best;
  hit.normal = n;
  return true;
}

}  // namespace scene
}  // namespace kinegrad
