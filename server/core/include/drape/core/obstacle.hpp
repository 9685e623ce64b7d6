#pragma once
// Rigid obstacles the cloth collides with: spheres, oriented boxes, oriented capped cylinders
// (a table, the drape tester's support disc) and infinite planes.

#include <optional>
#include <string>
#include <string_view>

#include "drape/core/types.hpp"

namespace drape {

enum class ObstacleShape { sphere, box, plane, cylinder };
std::string_view obstacle_shape_name(ObstacleShape shape);
std::optional<ObstacleShape> parse_obstacle_shape(std::string_view name);

// Contact response of one obstacle (see src/contact.hpp and the README for the equations).
struct ContactParams {
  double static_friction = 0.5;   // mu_s >= 0: a particle sticks while |v_t| <= mu_s * |dv_n|
  double kinetic_friction = 0.4;  // mu_k, 0 <= mu_k <= mu_s: sliding deceleration mu_k * |dv_n| / dt
  double restitution = 0.0;       // e in [0, 1]: inward normal velocity becomes -e * v_n
  double relaxation = 0.0;        // c in [0, 1]: extra outward velocity c * d / dt for depth d
};

// A rigid obstacle moving with constant linear velocity and spinning about its centre with
// constant angular velocity. Only the fields of its shape are used.
struct Obstacle {
  ObstacleShape shape = ObstacleShape::sphere;
  Vec3 center = Vec3::Zero();            // m; for a plane, a point on the plane
  Vec3 velocity = Vec3::Zero();          // m/s, the obstacle moves as center + velocity * t
  Vec3 angular_velocity = Vec3::Zero();  // rad/s, omega: it turns about its centre by |omega| t
                                         // around omega, its surface moving at velocity + omega x (p - center)
  double radius = 0.25;                  // m, sphere or cylinder
  Vec3 half_extents{0.25, 0.25, 0.25};   // m, box half sizes along its local axes
  double half_height = 0.25;             // m, cylinder: half its length along its local y axis
  Mat3 rotation = Mat3::Identity();      // box, cylinder: columns are its local axes in world space
                                         // (a cylinder's axis is the second, local y)
  Vec3 normal{0.0, 1.0, 0.0};            // plane: unit outward normal (the free side)
  ContactParams contact{};
};

// Empty if valid, otherwise a readable reason.
std::string validate(const Obstacle& obstacle);

// The velocity of the obstacle's surface at point p (m), m/s.
inline Vec3 surface_velocity(const Obstacle& o, const Vec3& p) {
  return o.velocity + o.angular_velocity.cross(p - o.center);
}
// The obstacle t seconds later: moved by velocity t, and a box's axes or a plane's normal turned
// by angular_velocity t (a sphere's shape does not change as it spins).
Obstacle moved(const Obstacle& o, double t);

// Axis-aligned bounds; a plane has none (it is treated as overlapping every cloth).
struct Aabb {
  Vec3 lo = Vec3::Constant(1e300);
  Vec3 hi = Vec3::Constant(-1e300);
  bool overlaps(const Aabb& other) const {
    return (lo.array() <= other.hi.array()).all() && (other.lo.array() <= hi.array()).all();
  }
};
Aabb bounds(const Obstacle& obstacle);

// A particle found inside an obstacle: the nearest surface point, the outward unit normal there
// and the penetration depth d >= 0.
struct Penetration {
  Vec3 surface;
  Vec3 normal;
  double depth;
};
std::optional<Penetration> penetration(const Obstacle& obstacle, const Vec3& point);
// The same for a particle that moved to `point` from `from` over a step, where the obstacle
// was `was` (the obstacle `now` earlier, moved(): its own motion is taken out, so that only the
// particle's motion relative to it counts). A box or cylinder holds the particle at the face it
// came in through, not at the nearest one (the face of the box's slab it entered last, the
// cylinder's cap or side, whichever it crossed last): a step that carries a particle past the
// middle of a thin box or table top puts it back on the side it came from. With `through`, a
// path that went through a box, cylinder or sphere within the step (ending outside it, beyond)
// is a contact too, at the face it came in through, with the depth of the end point behind that
// face. If `from` was inside already, and for a plane, as penetration(now, point).
std::optional<Penetration> penetration(const Obstacle& was, const Vec3& from, const Obstacle& now, const Vec3& point,
                                       bool through);

// A box's local frame: local = R^T (world - center), world = center + R local. Written out as
// scalar sums so that results do not depend on the instruction set (no fused multiply-adds).
Vec3 to_box_frame(const Obstacle& box, const Vec3& world);
Vec3 from_box_frame(const Obstacle& box, const Vec3& local);

// True if some point of the box [lo, hi] could be inside the obstacle (a conservative test).
bool may_touch(const Obstacle& obstacle, const Aabb& box);

}  // namespace drape
