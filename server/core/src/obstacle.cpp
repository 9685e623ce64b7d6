#include "drape/core/obstacle.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "names.hpp"

namespace drape {

namespace {
constexpr detail::Named<ObstacleShape> kShapes[] = {
    {ObstacleShape::sphere, "sphere"},
    {ObstacleShape::box, "box"},
    {ObstacleShape::plane, "plane"},
    {ObstacleShape::cylinder, "cylinder"},
};
}  // namespace

std::string_view obstacle_shape_name(ObstacleShape shape) { return detail::name_of(kShapes, shape); }

std::optional<ObstacleShape> parse_obstacle_shape(std::string_view name) { return detail::value_of(kShapes, name); }

Obstacle moved(const Obstacle& o, double t) {
  Obstacle out = o;
  out.center += t * o.velocity;
  const double angle = o.angular_velocity.norm() * t;  // rad
  if (angle != 0.0 && o.shape != ObstacleShape::sphere) {
    const Mat3 turn = Eigen::AngleAxisd(angle, o.angular_velocity.normalized()).toRotationMatrix();
    out.rotation = turn * o.rotation;
    out.normal = (turn * o.normal).normalized();
  }
  return out;
}

std::string validate(const Obstacle& o) {
  std::ostringstream out;
  const ContactParams& c = o.contact;
  const auto in = [](double x, double lo, double hi) { return std::isfinite(x) && x >= lo && x <= hi; };
  if (!o.center.allFinite() || o.center.norm() > 1e6) {
    out << "center must be finite and within 1e6 m";
  } else if (!o.velocity.allFinite() || o.velocity.norm() > 1e4) {
    out << "velocity must be finite with magnitude at most 1e4 m/s";
  } else if (!o.angular_velocity.allFinite() || o.angular_velocity.norm() > 1e4) {
    out << "angular_velocity must be finite with magnitude at most 1e4 rad/s";
  } else if ((o.shape == ObstacleShape::sphere || o.shape == ObstacleShape::cylinder) &&
             !(in(o.radius, 0.0, 1e6) && o.radius > 0.0)) {
    out << "radius must be a finite number in (0, 1e6] m, got " << o.radius;
  } else if (o.shape == ObstacleShape::box && !(o.half_extents.allFinite() && (o.half_extents.array() > 0.0).all() &&
                                                o.half_extents.maxCoeff() <= 1e6)) {
    out << "half_extents must be three finite numbers in (0, 1e6] m";
  } else if (o.shape == ObstacleShape::cylinder && !(in(o.half_height, 0.0, 1e6) && o.half_height > 0.0)) {
    out << "half_height must be a finite number in (0, 1e6] m, got " << o.half_height;
  } else if ((o.shape == ObstacleShape::box || o.shape == ObstacleShape::cylinder) &&
             !(o.rotation.allFinite() && (o.rotation.transpose() * o.rotation - Mat3::Identity()).norm() < 1e-6 &&
               o.rotation.determinant() > 0.0)) {
    out << "rotation must be a proper rotation";
  } else if (o.shape == ObstacleShape::plane && !(o.normal.allFinite() && std::abs(o.normal.norm() - 1.0) < 1e-6)) {
    out << "normal must be a unit vector";
  } else if (!in(c.static_friction, 0.0, 100.0) || !in(c.kinetic_friction, 0.0, c.static_friction)) {
    out << "friction must satisfy 0 <= kinetic <= static <= 100";
  } else if (!in(c.restitution, 0.0, 1.0)) {
    out << "restitution must be in [0, 1], got " << c.restitution;
  } else if (!in(c.relaxation, 0.0, 1.0)) {
    out << "relaxation must be in [0, 1], got " << c.relaxation;
  }
  return out.str();
}

Vec3 to_box_frame(const Obstacle& box, const Vec3& world) {
  const Vec3 d = world - box.center;
  const Mat3& r = box.rotation;
  return {r(0, 0) * d[0] + r(1, 0) * d[1] + r(2, 0) * d[2], r(0, 1) * d[0] + r(1, 1) * d[1] + r(2, 1) * d[2],
          r(0, 2) * d[0] + r(1, 2) * d[1] + r(2, 2) * d[2]};
}

Vec3 from_box_frame(const Obstacle& box, const Vec3& local) {
  const Mat3& r = box.rotation;
  return {box.center[0] + (r(0, 0) * local[0] + r(0, 1) * local[1] + r(0, 2) * local[2]),
          box.center[1] + (r(1, 0) * local[0] + r(1, 1) * local[1] + r(1, 2) * local[2]),
          box.center[2] + (r(2, 0) * local[0] + r(2, 1) * local[1] + r(2, 2) * local[2])};
}

Aabb bounds(const Obstacle& o) {
  Aabb box;
  switch (o.shape) {
    case ObstacleShape::sphere:
      box.lo = o.center.array() - o.radius;
      box.hi = o.center.array() + o.radius;
      break;
    case ObstacleShape::box: {
      Vec3 reach;  // |R| h, the half size of the box's bounds
      for (int c = 0; c < 3; ++c) {
        reach[c] = std::abs(o.rotation(c, 0)) * o.half_extents[0] + std::abs(o.rotation(c, 1)) * o.half_extents[1] +
                   std::abs(o.rotation(c, 2)) * o.half_extents[2];
      }
      box.lo = o.center - reach;
      box.hi = o.center + reach;
      break;
    }
    case ObstacleShape::cylinder: {
      // Along world axis c the axis a reaches H |a_c| and the rim R sqrt(1 - a_c^2).
      const Vec3 axis = o.rotation.col(1);
      Vec3 reach;
      for (int c = 0; c < 3; ++c) {
        reach[c] = o.half_height * std::abs(axis[c]) + o.radius * std::sqrt(std::max(0.0, 1.0 - axis[c] * axis[c]));
      }
      box.lo = o.center - reach;
      box.hi = o.center + reach;
      break;
    }
    case ObstacleShape::plane:
      box.lo = Vec3::Constant(-std::numeric_limits<double>::infinity());
      box.hi = Vec3::Constant(std::numeric_limits<double>::infinity());
      break;
  }
  return box;
}

std::optional<Penetration> penetration(const Obstacle& o, const Vec3& p) {
  switch (o.shape) {
    case ObstacleShape::sphere: {
      const Vec3 r = p - o.center;
      const double r2 = r.squaredNorm();
      if (r2 >= o.radius * o.radius) return std::nullopt;
      const double distance = std::sqrt(r2);
      // At the very centre any direction is nearest; push up.
      const Vec3 n = distance > 0.0 ? Vec3(r / distance) : Vec3(0.0, 1.0, 0.0);
      return Penetration{o.center + o.radius * n, n, o.radius - distance};
    }
    case ObstacleShape::box: {
      const Vec3 q = to_box_frame(o, p);
      const Vec3 gap = o.half_extents - q.cwiseAbs();  // > 0 on every axis when inside
      if ((gap.array() <= 0.0).any()) return std::nullopt;
      Eigen::Index axis = 0;
      gap.minCoeff(&axis);  // the nearest face
      const double side = q[axis] < 0.0 ? -1.0 : 1.0;
      Vec3 surface = q;
      surface[axis] = side * o.half_extents[axis];
      return Penetration{from_box_frame(o, surface), side * o.rotation.col(axis), gap[axis]};
    }
    case ObstacleShape::cylinder: {
      // In the cylinder's frame: r from its axis (local y), a along it. Inside when r < R and
      // |a| < H; out through the nearer of the side (R - r away) and a cap (H - |a|).
      const Vec3 q = to_box_frame(o, p);
      const double r = std::hypot(q.x(), q.z());
      const double side_gap = o.radius - r, cap_gap = o.half_height - std::abs(q.y());
      if (side_gap <= 0.0 || cap_gap <= 0.0) return std::nullopt;
      Vec3 surface = q;
      if (side_gap < cap_gap && r > 0.0) {
        surface.x() *= o.radius / r;
        surface.z() *= o.radius / r;
        const Vec3 radial = o.rotation * Vec3(q.x() / r, 0.0, q.z() / r);
        return Penetration{from_box_frame(o, surface), radial, side_gap};
      }
      const double side = q.y() < 0.0 ? -1.0 : 1.0;
      surface.y() = side * o.half_height;
      return Penetration{from_box_frame(o, surface), side * o.rotation.col(1), cap_gap};
    }
    case ObstacleShape::plane: {
      const double height = o.normal.dot(p - o.center);
      if (height >= 0.0) return std::nullopt;
      return Penetration{p - height * o.normal, o.normal, -height};
    }
  }
  return std::nullopt;
}

namespace {

// When the segment a + t (b - a), t in [0, 1], is inside the slab |q| < half: (t_in, t_out),
// with `side` the sign of the face it comes in through; empty if never.
struct Span {
  double in, out;
};
std::optional<Span> slab_span(double a, double b, double half, double& side) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double d = b - a;
  side = d > 0.0 ? -1.0 : 1.0;
  if (d == 0.0) return std::abs(a) < half ? std::optional<Span>(Span{-kInf, kInf}) : std::nullopt;
  const double t1 = (-half - a) / d, t2 = (half - a) / d;
  return Span{std::min(t1, t2), std::max(t1, t2)};
}

// The same for the disc |q_r| < R of the radial part q_r = (q_x, q_z): the roots of
// |a_r + t d_r|^2 = R^2.
std::optional<Span> disc_span(const Vec3& a, const Vec3& b, double radius) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double dx = b.x() - a.x(), dz = b.z() - a.z();
  const double dd = dx * dx + dz * dz, ad = a.x() * dx + a.z() * dz;
  const double c = a.x() * a.x() + a.z() * a.z() - radius * radius;
  if (dd == 0.0) return c < 0.0 ? std::optional<Span>(Span{-kInf, kInf}) : std::nullopt;
  const double disc = ad * ad - dd * c;
  if (disc <= 0.0) return std::nullopt;
  const double root = std::sqrt(disc);
  return Span{(-ad - root) / dd, (-ad + root) / dd};
}

// Whether a path that comes in at t_in and goes out at t_out came in during the step: from
// outside (t_in >= 0), before its end (t_in <= 1), and is inside at all (t_in < t_out).
bool came_in(double t_in, double t_out) { return t_in >= 0.0 && t_in <= 1.0 && t_in < t_out; }

// The face of a box through which the path from local a to local b came in, if it did: the
// slab it entered last (a segment enters a box at the latest of its three slab entries and
// leaves at the earliest exit). The contact's depth is b's distance behind that face, and its
// surface point b on the face (clamped to it if b is out past the box).
std::optional<Penetration> box_entry(const Obstacle& o, const Vec3& a, const Vec3& b) {
  int axis = 0;
  double t_in = -std::numeric_limits<double>::infinity(), t_out = std::numeric_limits<double>::infinity(), side = 1.0;
  for (int k = 0; k < 3; ++k) {
    double s = 1.0;
    const auto span = slab_span(a[k], b[k], o.half_extents[k], s);
    if (!span) return std::nullopt;
    if (span->in > t_in) {
      t_in = span->in;
      axis = k;
      side = s;
    }
    t_out = std::min(t_out, span->out);
  }
  if (!came_in(t_in, t_out)) return std::nullopt;
  Vec3 surface = b.cwiseMax(-o.half_extents).cwiseMin(o.half_extents);
  surface[axis] = side * o.half_extents[axis];
  return Penetration{from_box_frame(o, surface), side * o.rotation.col(axis), o.half_extents[axis] - side * b[axis]};
}

// The same for a cylinder (axis local y, radius R, half length H): through a cap if the path
// crossed the cap's plane after the rim's circle, else through the side, held on the side's
// tangent plane at the point it came in.
std::optional<Penetration> cylinder_entry(const Obstacle& o, const Vec3& a, const Vec3& b) {
  double side = 1.0;
  const auto cap = slab_span(a.y(), b.y(), o.half_height, side);
  const auto rim = disc_span(a, b, o.radius);
  if (!cap || !rim) return std::nullopt;
  if (!came_in(std::max(cap->in, rim->in), std::min(cap->out, rim->out))) return std::nullopt;
  if (cap->in >= rim->in) {
    Vec3 surface = b;
    const double r = std::hypot(b.x(), b.z());
    if (r > o.radius) surface *= o.radius / r;
    surface.y() = side * o.half_height;
    return Penetration{from_box_frame(o, surface), side * o.rotation.col(1), o.half_height - side * b.y()};
  }
  const Vec3 at = a + rim->in * (b - a);
  const Vec3 n(at.x() / o.radius, 0.0, at.z() / o.radius);  // outward, where it came in
  const double depth = o.radius - n.dot(Vec3(b.x(), 0.0, b.z()));
  if (!(depth > 0.0)) return std::nullopt;
  Vec3 surface = b + depth * n;
  surface.y() = std::clamp(surface.y(), -o.half_height, o.half_height);
  return Penetration{from_box_frame(o, surface), o.rotation * n, depth};
}

// The same for a sphere, relative to its centre: the tangent plane where the path came in.
std::optional<Penetration> sphere_entry(const Obstacle& o, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double dd = d.squaredNorm(), ad = a.dot(d), c = a.squaredNorm() - o.radius * o.radius;
  if (dd == 0.0 || ad * ad - dd * c <= 0.0) return std::nullopt;
  const double root = std::sqrt(ad * ad - dd * c);
  const double t_in = (-ad - root) / dd, t_out = (-ad + root) / dd;
  if (!came_in(t_in, t_out)) return std::nullopt;
  const Vec3 n = (a + t_in * d) / o.radius;
  const double depth = o.radius - n.dot(b);
  if (!(depth > 0.0)) return std::nullopt;  // a graze: the end is outside the entry's tangent plane
  return Penetration{o.center + b + depth * n, n, depth};
}

}  // namespace

std::optional<Penetration> penetration(const Obstacle& was, const Vec3& from, const Obstacle& now, const Vec3& point,
                                       bool through) {
  auto inside = penetration(now, point);
  if (!inside && !through) return std::nullopt;
  switch (now.shape) {
    case ObstacleShape::sphere:
      // Inside at the end: out along the radius, the way in for any path that does not pass
      // the centre; past it (through the sphere within the step): back where it came in.
      return inside ? inside : sphere_entry(now, from - was.center, point - now.center);
    case ObstacleShape::box:
    case ObstacleShape::cylinder: {
      const Vec3 a = to_box_frame(was, from), b = to_box_frame(now, point);
      auto entered = now.shape == ObstacleShape::box ? box_entry(now, a, b) : cylinder_entry(now, a, b);
      return entered ? entered : inside;
    }
    case ObstacleShape::plane:  // a half-space: nothing passes through it
      break;
  }
  return inside;
}

bool may_touch(const Obstacle& o, const Aabb& box) {
  if (o.shape != ObstacleShape::plane) return bounds(o).overlaps(box);
  // The box corner deepest along -n decides: is it below the plane?
  Vec3 deepest;
  for (int c = 0; c < 3; ++c) deepest[c] = o.normal[c] > 0.0 ? box.lo[c] : box.hi[c];
  return o.normal.dot(deepest - o.center) < 0.0;
}

}  // namespace drape
