// The frame loop: cloths near each other step together, each step followed by obstacle contacts,
// the cloth contact pass and the health check; each frame by the frame's checks and sleep.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "world.hpp"

namespace drape {

FrameReport Simulation::World::advance(double duration) {
  FrameReport report;
  std::vector<ClothFrame> frames;
  for (const std::vector<ClothEntry*>& group : contact_groups(duration)) {
    advance_group(group, duration, frames);
    for (std::size_t k = 0; k < group.size(); ++k) {
      report.substeps = std::max(report.substeps, frames[k].steps);
      if (frames[k].steps > 0) report.dt = frames[k].last_dt;
      report.substeps_capped = report.substeps_capped || frames[k].capped;
      if (group[k]->data.health.diverged) report.diverged.push_back(group[k]->id);
    }
  }
  std::sort(report.diverged.begin(), report.diverged.end());
  for (auto& [id, o] : obstacles) o = moved(o, duration);
  time += duration;
  return report;
}

// The cloths to step this frame, in groups that step together: with contact between cloths, the
// cloths whose bounds, grown by a reach of 2 (|v|max T + |g| T^2) plus their thickness (|v|max
// the fastest particle's speed now, pins' included), overlap (all of them without the
// distant_cloths skip)
// (and a sleeping cloth that an awake one may reach wakes up to join it); otherwise each awake
// cloth alone. Groups and their members are in the order of the cloths' ids.
std::vector<std::vector<ClothEntry*>> Simulation::World::contact_groups(double duration) {
  std::vector<ClothEntry*> candidates;  // every healthy cloth
  std::vector<char> awake;
  for (auto& [id, e] : cloths) {
    ClothData& d = e.data;
    if (d.health.diverged) continue;
    if (d.asleep && moving_obstacle_near(d.sleep_box, duration)) wake(e);
    candidates.push_back(&e);
    awake.push_back(!d.asleep);
  }
  const int n = static_cast<int>(candidates.size());
  std::vector<int> root(n);
  std::iota(root.begin(), root.end(), 0);
  if (cloth_contact.enabled && n > 1) {
    std::vector<Aabb> reach(n);
    for (int k = 0; k < n; ++k) {
      const ClothData& d = candidates[k]->data;
      Aabb box = awake[k] ? detail::bounds(d.model, d.x) : d.sleep_box;
      const double speed = awake[k] ? std::sqrt(d.v.square().rowwise().sum().maxCoeff()) : 0.0;
      const double grow = 2.0 * (speed * duration + d.model.forces.gravity.norm() * duration * duration);
      box.lo.array() -= grow + d.model.thickness;
      box.hi.array() += grow + d.model.thickness;
      reach[k] = box;
    }
    const auto find = [&](int k) {
      while (root[k] != k) k = root[k] = root[root[k]];
      return k;
    };
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        if (!(awake[a] || awake[b]) || candidates[a]->tree.empty() || candidates[b]->tree.empty()) continue;
        if (skips.distant_cloths && !reach[a].overlaps(reach[b])) continue;
        const int ra = find(a), rb = find(b);
        if (ra != rb) root[std::max(ra, rb)] = std::min(ra, rb);
      }
    }
    for (int k = 0; k < n; ++k) root[k] = find(k);
  }
  // A group with an awake member steps, its sleepers woken; the rest sleep on.
  std::vector<char> stepped(n, 0);
  for (int k = 0; k < n; ++k) stepped[root[k]] = stepped[root[k]] || awake[k];
  std::vector<std::vector<ClothEntry*>> groups;
  std::vector<int> group_of(n, -1);
  for (int k = 0; k < n; ++k) {
    if (!stepped[root[k]]) {
      ++counters.sleeping_skips;
      continue;
    }
    if (!awake[k]) wake(*candidates[k]);
    if (group_of[root[k]] < 0) {
      group_of[root[k]] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[group_of[root[k]]].push_back(candidates[k]);
  }
  return groups;
}

void Simulation::World::advance_group(const std::vector<ClothEntry*>& group, double duration,
                                      std::vector<ClothFrame>& frames) {
  const std::size_t n = group.size();
  frames.assign(n, ClothFrame{});
  std::vector<char> check_energy(n);
  std::vector<double> energy_before(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    ClothData& d = group[k]->data;
    d.contact = ContactStats{};
    check_energy[k] = conserves_energy(d);
    if (check_energy[k]) energy_before[k] = detail::energy(d.model, d.x, d.v).total();
  }
  if (stepping.method == Method::dopri5) {
    step_dopri5_group(group, duration, frames);
  } else {
    step_fixed_group(group, duration, frames);
  }
  for (std::size_t k = 0; k < n; ++k) {
    ClothEntry& e = *group[k];
    if (e.data.health.diverged || !check_frame(e, duration, check_energy[k], energy_before[k])) continue;
    keep_as_good(e);
    update_sleep(e, duration);
  }
}

// Fixed-step methods: n = the most steps any member needs, n equal steps of T / n for all.
void Simulation::World::step_fixed_group(const std::vector<ClothEntry*>& group, double duration,
                                         std::vector<ClothFrame>& frames) {
  int n = 1;
  for (const ClothEntry* e : group) n = std::max(n, substeps(e->data, duration));
  const double h = duration / n;
  std::vector<char> alive(group.size(), 1);
  for (std::size_t k = 0; k < group.size(); ++k) {
    frames[k].capped = stepping.substeps == 0 && h > step_cap(group[k]->data) * (1.0 + 1e-12);
    frames[k].last_dt = h;
  }
  // An implicit method's error control: the smallest step any of a member's steps proposed.
  std::vector<double> proposed(group.size(), std::numeric_limits<double>::infinity());
  ContactInterval interval = contact_interval(group);
  for (int s = 0; s < n && std::find(alive.begin(), alive.end(), 1) != alive.end(); ++s) {
    open_contact_interval(group, alive, interval, s * h);
    for (std::size_t k = 0; k < group.size(); ++k) {
      if (!alive[k]) continue;
      ClothEntry& e = *group[k];
      steer_pins(e, h);
      if (is_implicit(stepping.method)) {
        if (!step_implicit(e, h, s * h, proposed[k])) {
          alive[k] = 0;
          continue;
        }
      } else {
        detail::step_fixed(stepping.method, context(e), e.ws, e.data.x, e.data.v, h);
      }
      move_pins(e.data, h);
      ++frames[k].steps;
    }
    finish_group_step(group, alive, h, (s + 1) * h, s + 1 == n, interval);
  }
  for (std::size_t k = 0; k < group.size(); ++k) {
    if (std::isfinite(proposed[k])) group[k]->data.next_h = proposed[k];
  }
}

// An implicit method's step of h, starting t_start into the frame; false (the cloth diverged,
// its state as before the step) if its Newton iteration never converged or the state is not
// finite. The obstacles act inside the step (implicit.hpp): the particles the last step's
// contacts pushed are held on their contact planes, and a particle the solution puts inside an
// obstacle is held on the plane of the face it came in by (a nanometre inside it, so that the
// contact pass after the step finds it touching) and the step solved again, up to
// kMostContactRounds times; what is still inside after that is left to the contact pass. With
// auto_dt (and no fixed substeps) the step's error is controlled (implicit.hpp): h_next becomes
// at most the next step its accepted round proposes.
bool Simulation::World::step_implicit(ClothEntry& e, double h, double t_start, double& h_next) {
  detail::NewtonSettings newton;
  newton.tolerance = stepping.newton_tolerance;
  newton.iterations = stepping.newton_iterations;
  newton.must_converge = stepping.newton_must_converge;
  newton.solver = stepping.linear_solver;
  newton.cg_tolerance = stepping.cg_tolerance;
  newton.step_tolerance = stepping.auto_dt && stepping.substeps == 0 ? stepping.tolerance : 0.0;
  ClothData& d = e.data;
  planes.clear();
  for (const auto& [p, normal] : e.held) {
    if (p < d.x.rows()) planes.push_back({p, normal, normal.dot(d.x.row(p).matrix().transpose())});
  }
  placed.clear();
  placed_before.clear();
  for (const auto& [id, o] : obstacles) {
    placed.push_back(moved(o, t_start + h));
    placed_before.push_back(moved(o, t_start));
  }
  const detail::StepHistory before = d.history;
  for (int round = 0;; ++round) {
    double proposed = std::numeric_limits<double>::infinity();
    const detail::ImplicitOutcome outcome =
        detail::step_implicit(stepping.method, context(e), e.ws, d.x, d.v, h, newton, planes, d.history, proposed);
    switch (outcome) {
      case detail::ImplicitOutcome::converged:
        break;
      case detail::ImplicitOutcome::not_converged:
        return diverge(d, t_start,
                       "Newton's iteration did not converge in " + std::to_string(stepping.newton_iterations) +
                           " iterations, even on 1/16 of the step");
      case detail::ImplicitOutcome::non_finite:
        return diverge(d, t_start, "non-finite state");
    }
    if (round == kMostContactRounds || !hold_entered(e)) {
      h_next = std::min(h_next, proposed);
      return true;
    }
    d.x = e.ws.x_out;  // the state before the step, to take it again
    d.v = e.ws.v_out;
    d.history = before;
    ++counters.contact_rounds;
  }
}

// Appends to `planes` each free particle not on one yet that the step has put inside an
// obstacle, or through it: the plane of the face it came in by, kHoldDepth inside (the step
// puts it on the plane to round-off). True if there were any.
bool Simulation::World::hold_entered(ClothEntry& e) {
  const ClothData& d = e.data;
  const std::size_t had = planes.size();
  held_now.assign(d.x.rows(), 0);
  for (const detail::ContactPlane& plane : planes) held_now[plane.particle] = 1;
  for (const Pin& pin : d.pins) held_now[pin.particle] = 1;  // not unknowns
  for (int p = 0; p < d.model.particle_count(); ++p) {
    if (held_now[p] || !d.model.present(p)) continue;
    const Vec3 from = e.ws.x_out.row(p).transpose(), to = d.x.row(p).transpose();
    for (std::size_t k = 0; k < placed.size(); ++k) {
      const auto hit = penetration(placed_before[k], from, placed[k], to, true);
      if (!hit) continue;
      planes.push_back({p, hit->normal, hit->normal.dot(hit->surface) - kHoldDepth});
      break;
    }
  }
  return planes.size() > had;
}

// dopri5: every member tries the smallest step any of them proposes; if one rejects it, those
// that accepted it take it back (their state before it is still in the workspace) and all try
// the rejecting member's new proposal. Alone, a cloth steps exactly as its own controller says.
void Simulation::World::step_dopri5_group(const std::vector<ClothEntry*>& group, double duration,
                                          std::vector<ClothFrame>& frames) {
  const std::size_t n = group.size();
  std::vector<double> cap(n), h(n), h_next(n);
  std::vector<char> alive(n, 1), accepted(n, 0);
  for (std::size_t k = 0; k < n; ++k) {
    const ClothData& d = group[k]->data;
    cap[k] = step_cap(d);
    h[k] = d.next_h > 0.0 ? std::min(d.next_h, cap[k]) : cap[k];
  }
  const auto any_alive = [&] { return std::find(alive.begin(), alive.end(), 1) != alive.end(); };
  double t = 0.0;
  int steps = 0;
  ContactInterval interval = contact_interval(group);
  while (t < duration && any_alive()) {
    open_contact_interval(group, alive, interval, t);
    if (steps == stepping.max_substeps) {
      for (std::size_t k = 0; k < n; ++k) {
        if (!alive[k]) continue;
        frames[k].capped = true;
        diverge(group[k]->data, t, "dopri5 needed more than max_substeps steps in one frame");
      }
      break;
    }
    double step = duration - t;
    for (std::size_t k = 0; k < n; ++k) {
      if (alive[k]) step = std::min(step, h[k]);
    }
    bool rejected = false;
    for (std::size_t k = 0; k < n; ++k) {
      accepted[k] = 0;
      if (!alive[k]) continue;
      ClothEntry& e = *group[k];
      steer_pins(e, step);
      switch (detail::step_dopri5(context(e), e.ws, e.data.x, e.data.v, step, stepping.tolerance, h_next[k])) {
        case detail::TrialStep::accepted:
          accepted[k] = 1;
          break;
        case detail::TrialStep::rejected:
          rejected = true;
          h[k] = h_next[k];
          if (!(h[k] > 1e-14)) {
            diverge(e.data, t, "dopri5 step size underflow");
            alive[k] = 0;
          }
          break;
        case detail::TrialStep::non_finite:
          diverge(e.data, t, "non-finite state");
          alive[k] = 0;
          break;
      }
    }
    if (rejected) {
      for (std::size_t k = 0; k < n; ++k) {
        if (!accepted[k]) continue;
        ClothEntry& e = *group[k];
        e.data.x.swap(e.ws.x_out);
        e.data.v.swap(e.ws.v_out);
        e.ws.invalidate();  // its first stage is recomputed, to the same bits, from (x, v)
      }
      continue;
    }
    t += step;
    ++steps;
    for (std::size_t k = 0; k < n; ++k) {
      if (!alive[k]) continue;
      move_pins(group[k]->data, step);
      ++frames[k].steps;
      frames[k].last_dt = step;
      // Keep the controller's proposal unless the step was cut short (by the frame's end or by
      // another member's smaller step).
      h[k] = std::min(cap[k], step < h[k] ? std::max(h_next[k], h[k]) : h_next[k]);
    }
    finish_group_step(group, alive, step, t, !(t < duration), interval);
  }
  for (std::size_t k = 0; k < n; ++k) group[k]->data.next_h = h[k];
}

// Contact between cloth surfaces is resolved once per contact interval: a run of steps after
// which the pass (cloth_contact.hpp) takes the positions at the interval's start as x0 and those
// at its end as x1, and guarantees the motion between them as if each particle moved on a
// straight line. The steps inside an interval are stages of that motion, like the stages of an
// RK4 step: no frame, snapshot or check sees them. An interval ends with the frame, or when one
// more step would take it past its budget T: the time in which, at the group's fastest speed
// |v|max now and with gravity's |g| added to every relative acceleration, two features may close
// by at most kContactReach lattice spacings s (the group's smallest):
//   2 |v|max T + |g| T^2 = kContactReach s   =>   T = (sqrt(|v|max^2 + |g| kContactReach s) - |v|max) / |g|.
// A cloth that moves slowly and touches nothing so pays for one pass per frame, a falling one for
// a pass every few steps, and a fast one (T below the step) for a pass after every step. The
// guarantee does not rest on T: the certificate and the impact zones hold for any motion; T
// keeps the motion between passes within the size of a feature, where the response's closest
// points, taken at x0, still describe the contact, and where the swept boxes stay tight.
// Contact itself acts only at passes, so while surfaces touch (the last pass found candidate
// pairs, features within their thickness, of some member: ClothData::touching) every interval
// is one step, as obstacle contact is: over a longer one the steps inside it see a layer sink
// into the one it rests on, their springs answer that, and the pass's correction at the end
// leaves the springs' answer in the velocities; layers draped over an edge then never settle (a
// stack on a box kept 0.1 to 0.4 m/s of RMS speed, and its top cloth slid off).
namespace {
constexpr double kContactReach = 0.5;  // lattice spacings
}

Simulation::World::ContactInterval Simulation::World::contact_interval(const std::vector<ClothEntry*>& group) const {
  ContactInterval interval;
  for (const ClothEntry* e : group) {
    if (e->tree.empty()) continue;
    interval.needed = interval.needed || e->data.model.self_collision || (cloth_contact.enabled && group.size() > 1);
  }
  return interval;
}

void Simulation::World::open_contact_interval(const std::vector<ClothEntry*>& group, const std::vector<char>& alive,
                                              ContactInterval& interval, double t) {
  if (!interval.needed || interval.open) return;
  interval.open = true;
  interval.start = t;
  double speed2 = 0.0, gravity = 0.0, spacing = std::numeric_limits<double>::infinity();
  bool touching = false;
  for (std::size_t k = 0; k < group.size(); ++k) {
    ClothEntry& e = *group[k];
    if (!alive[k] || e.tree.empty()) continue;
    e.contact_start = e.data.x;
    touching = touching || e.data.touching;
    if (!skips.contact_intervals) continue;
    speed2 = std::max(speed2, e.data.v.square().rowwise().sum().maxCoeff());
    gravity = std::max(gravity, e.data.model.forces.gravity.norm());
    spacing = std::min({spacing, e.data.model.cell_u, e.data.model.cell_v});
  }
  if (!skips.contact_intervals || touching) {
    interval.budget = 0.0;  // a pass after every step
    return;
  }
  const double speed = std::sqrt(speed2), reach = kContactReach * spacing;
  interval.budget = gravity > 0.0 ? (std::sqrt(speed2 + gravity * reach) - speed) / gravity
                    : speed > 0.0 ? reach / (2.0 * speed)
                                  : std::numeric_limits<double>::infinity();
}

// After a step of the group: each member's obstacle contacts and speed check; then, if the
// contact interval is due, the contacts between the surfaces of the healthy members over the
// whole interval, and their speeds again where those changed.
void Simulation::World::finish_group_step(const std::vector<ClothEntry*>& group, std::vector<char>& alive, double h,
                                          double t_end, bool frame_end, ContactInterval& interval) {
  for (std::size_t k = 0; k < group.size(); ++k) {
    if (!alive[k]) continue;
    ClothEntry& e = *group[k];
    resolve_obstacles(e, h, t_end);
    if (!check_step(e, t_end)) alive[k] = 0;
  }
  if (!interval.needed) {
    for (ClothEntry* e : group) e->tree.forget_end_cones();  // not refitted at this step's end
    return;
  }
  if (!frame_end && (t_end - interval.start) + h <= interval.budget) return;  // the interval goes on
  interval.open = false;
  std::vector<detail::ContactMember>& members = contact_members;
  members.clear();
  int particles = 0;
  for (std::size_t k = 0; k < group.size(); ++k) {
    ClothEntry& e = *group[k];
    if (!alive[k] || e.tree.empty()) continue;
    ClothData& d = e.data;
    members.push_back({&d.model, &d.pins, &e.contact_start, &d.x, &d.v, &e.tree, &d.contact, &e.held});
    particles += d.model.particle_count();
  }
  const double started = clock ? clock->seconds() : 0.0;
  contact_solver.resolve(members, cloth_contact, skips, t_end - interval.start,
                         particles >= min_parallel_particles ? executor : nullptr, counters);
  const double seconds = clock ? clock->seconds() - started : 0.0;
  counters.contact_seconds += seconds;
  std::size_t m = 0;
  for (std::size_t k = 0; k < group.size(); ++k) {
    ClothEntry& e = *group[k];
    if (!alive[k] || e.tree.empty()) continue;
    const detail::ContactMember& member = members[m++];
    e.data.contact.seconds += seconds * e.data.model.particle_count() / particles;
    e.data.touching = member.touching;
    if (member.touched) {
      e.tree.forget_end_cones();
    } else {
      e.tree.keep_end_cones();
    }
    if (member.failed) {
      diverge(e.data, t_end, "a contact between cloth surfaces could not be resolved");
      alive[k] = 0;
    } else if (member.touched) {
      e.ws.invalidate();  // the cached accelerations no longer match (x, v)
      note_speeds(e);
      if (!check_step(e, t_end)) alive[k] = 0;
    }
  }
}

detail::StepContext Simulation::World::context(ClothEntry& e) {
  return {e.data.model, e.data.pins, e.spans, executor, static_cast<int>(e.bands.size()), counters, clock};
}

// Grabbed pins chase their targets: velocity = (target - position) / max(time constant, h),
// at most kMaxGrabSpeed; turning pins take the chord of their circle over the step. The
// particle's velocity follows; the cached accelerations, which saw the old one in its
// neighbours' damping, are dropped.
void Simulation::World::steer_pins(ClothEntry& e, double h) {
  ClothData& d = e.data;
  Vec3 turned_about = Vec3::Zero();  // the last turn's omega and angle, and its rotation: the pins
  double turned_by = 0.0;            // of one edge share them
  Mat3 turn = Mat3::Identity();
  for (Pin& pin : d.pins) {
    Vec3 velocity;
    if (pin.grabbed) {
      velocity = (pin.target - pin.position) / std::max(kGrabTimeConstant, h);
      const double speed = velocity.norm();
      if (speed > kMaxGrabSpeed) velocity *= kMaxGrabSpeed / speed;
    } else if (pin.angular_velocity != Vec3::Zero() && pin.turn_left > 0.0) {
      const double angle = std::min(pin.angular_velocity.norm() * h, pin.turn_left);  // rad
      if (pin.angular_velocity != turned_about || angle != turned_by) {
        turn = Eigen::AngleAxisd(angle, pin.angular_velocity.normalized()).toRotationMatrix();
        turned_about = pin.angular_velocity;
        turned_by = angle;
      }
      velocity = (pin.pivot + turn * (pin.position - pin.pivot) - pin.position) / h;
    } else if (pin.angular_velocity != Vec3::Zero()) {  // its turn is done: a still pin from now on
      pin.angular_velocity = Vec3::Zero();
      velocity = Vec3::Zero();
    } else {
      continue;
    }
    if (velocity != pin.velocity) e.ws.invalidate();
    pin.velocity = velocity;
    d.v.row(pin.particle) = velocity.transpose().array();
  }
}

void Simulation::World::move_pins(ClothData& d, double h) {
  for (Pin& pin : d.pins) {
    pin.position += h * pin.velocity;
    if (pin.angular_velocity != Vec3::Zero()) pin.turn_left -= std::min(pin.angular_velocity.norm() * h, pin.turn_left);
  }
}

// The state at the end of a healthy frame, kept for restore_last_good; copied band by band.
void Simulation::World::keep_as_good(ClothEntry& e) {
  ClothData& d = e.data;
  const int bands = static_cast<int>(e.bands.size());
  auto copy_rows = [&](int t) {
    const auto [r0, r1] = detail::band_rows(t, bands, d.model.ny);
    const Eigen::Index begin = static_cast<Eigen::Index>(r0) * d.model.nx;
    const Eigen::Index count = static_cast<Eigen::Index>(r1 - r0) * d.model.nx;
    d.good_x.middleRows(begin, count) = d.x.middleRows(begin, count);
    d.good_v.middleRows(begin, count) = d.v.middleRows(begin, count);
  };
  parallel_for(executor, bands, copy_rows);
  d.good_pins = d.pins;
}

}  // namespace drape
