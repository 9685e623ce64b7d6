#pragma once
// The simulation: several cloths, obstacles and one integrator, advanced frame by frame.
//
// Every call is a plain function of the simulation's state; nothing here knows of clocks,
// threads (other than through Executor), files or messages. Invalid arguments are programmer
// errors (checked with assert): callers validate input with the validate() functions first.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "drape/core/clock.hpp"
#include "drape/core/cloth.hpp"
#include "drape/core/integrator.hpp"
#include "drape/core/obstacle.hpp"
#include "drape/core/parallel.hpp"
#include "drape/core/stability.hpp"
#include "drape/core/types.hpp"

namespace drape {

using ClothId = int;
using ObstacleId = int;

// A particle whose motion is prescribed: it is at `position` at the simulation's current time
// and moves with constant `velocity`. Inside a step, every integrator stage at time t + tau
// sees it at position + velocity * tau with velocity `velocity`; it is never integrated.
// A grab is a pin that chases `target`: at each step of size h its velocity is reset to
// (target - position) / max(kGrabTimeConstant, h), at most kMaxGrabSpeed.
// A turning pin (angular_velocity omega != 0) circles the axis along omega through `pivot`: at
// each step of size h its velocity is reset to the chord (pivot + R(a) (position - pivot) -
// position) / h of a turn by a = min(|omega| h, turn_left) about omega, so that it ends every
// step on its circle; once turn_left is used up it holds still.
struct Pin {
  int particle = 0;
  Vec3 position = Vec3::Zero();  // m
  Vec3 velocity = Vec3::Zero();  // m/s
  bool grabbed = false;
  Vec3 target = Vec3::Zero();            // m, for a grab
  Vec3 pivot = Vec3::Zero();             // m, for a turning pin
  Vec3 angular_velocity = Vec3::Zero();  // rad/s, for a turning pin
  double turn_left = 0.0;                // rad, of a turning pin's turn (+infinity: no end)
};
constexpr double kGrabTimeConstant = 0.05;  // s
constexpr double kMaxGrabSpeed = 100.0;     // m/s

// Divergence detection (checked after every step) and its limits.
struct HealthLimits {
  double max_speed = 1e3;       // m/s; any particle faster marks the cloth diverged
  double max_strain = 10.0;     // (L - L0) / L0 of any structural spring, checked once per frame
  double energy_growth = 0.05;  // undamped, unforced cloths only: relative growth of total
                                // energy over one frame that counts as divergence
  // Limits no motion reaches: only non-finite numbers count (for benchmarks that judge
  // divergence themselves, or must keep an unstable method stepping).
  static HealthLimits unlimited() { return {1e300, 1e300, 1e300}; }
};

struct ClothHealth {
  bool diverged = false;
  double time = 0.0;         // s, simulation time at which divergence was detected
  std::string reason;        // e.g. "non-finite position", "speed 3.1e+03 m/s above 1e+03 m/s"
  int divergence_count = 0;  // how many times this cloth diverged since it was made
};

// A cloth whose fastest particle stays below `speed` for `duration` goes to sleep: it is not
// stepped until a parameter change, an obstacle change, a grab or a pin change wakes it.
struct SleepSettings {
  bool enabled = true;
  double speed = 1e-3;    // m/s
  double duration = 0.5;  // s
};

// Work a scene does not need, and which is therefore skipped. Every skip is on by default and
// leaves the results unchanged (to the bit, but for the sign of a zero); each can be turned off
// to measure what it saves (drape bench skip). Sleeping, which does change the motion (a
// sleeping cloth stays put), is set with SleepSettings.
struct Skips {
  bool inactive_terms = true;    // force passes of wind of zero coefficient and of undamped springs' damping
  bool obstacle_culling = true;  // obstacles whose bounds miss a cloth's are not tested against its particles
  bool pinned_particles = true;  // the integrator does not update pinned particles
  bool flat_patches = true;      // lattice patches whose normals stay within a cone below 90 degrees
                                 // are not searched for self-contact (they cannot fold onto themselves)
  bool distant_cloths = true;    // cloths that cannot meet in a frame step apart, and patches of two
                                 // cloths whose bounds miss are not searched further
  bool contact_intervals = true;  // contact between cloth surfaces is resolved once per contact
                                  // interval (while no surfaces touch, the steps in which two
                                  // features can close by at most half a lattice spacing), not
                                  // after every step; the only skip besides sleeping that changes
                                  // the result (within the thickness)
};

// Contact between cloth surfaces (see the README's contact model): each cloth's self-contact
// (ClothSpec::self_collision) and, when enabled, contact between every two cloths, with Coulomb
// friction between the layers. Cloths whose bounds, grown by how far they may move in a frame,
// overlap step together (the same steps of the same size), so that contact between them is
// resolved at the same times: at the end of every contact interval (Skips::contact_intervals)
// and of every frame.
struct ClothContact {
  bool enabled = true;             // contact between different cloths
  double static_friction = 0.3;    // mu_s >= 0: layers stick while the slip is within mu_s times the push
  double kinetic_friction = 0.25;  // mu_k, 0 <= mu_k <= mu_s: sliding is slowed by mu_k times the push
};

// Empty if valid, otherwise a readable reason naming the field.
std::string validate(const ClothContact& contact);

// A cloth's contacts with itself and other cloths, counted over the last frame.
struct ContactStats {
  std::uint64_t candidates = 0;  // feature pairs the broad phase found near each other
  std::uint64_t contacts = 0;    // pairs the response pushed apart
  std::uint64_t fallbacks = 0;   // particles moved as impact zones (pairs that could not be certified)
  std::uint64_t failures = 0;    // steps with a contact that could not be resolved (the cloth diverges)
  // Seconds spent in the contact passes the cloth took part in, each pass's time shared among
  // its cloths in proportion to their particles (0 without a clock: set_clock).
  double seconds = 0.0;
};

// Counts of work actually done, for the tests and benchmarks of the skips.
struct WorkCounters {
  std::uint64_t steps = 0;                 // cloth steps
  std::uint64_t force_evaluations = 0;     // force kernel runs (one per stage per cloth)
  std::uint64_t wind_evaluations = 0;      // force kernel runs that included a wind pass
  std::uint64_t integrated_particles = 0;  // particle updates by the integrator
  std::uint64_t pin_updates = 0;           // prescribed-motion updates of pinned particles
  std::uint64_t collision_tests = 0;       // particle-against-obstacle tests
  std::uint64_t obstacles_culled = 0;      // obstacle-cloth pairs skipped by bounding boxes
  std::uint64_t sleeping_skips = 0;        // cloth-frames not stepped because asleep
  std::uint64_t rejected_steps = 0;        // steps rejected by the error control (dopri5, and the
                                           // implicit methods with auto_dt), taken again smaller
  std::uint64_t contact_passes = 0;        // passes of contact between cloth surfaces (one per contact interval)
  std::uint64_t contact_node_tests = 0;    // box tests between patch-tree nodes (cloth contact's broad phase)
  std::uint64_t contact_tests = 0;         // feature box tests of cloth contact's narrow phase
  std::uint64_t contact_candidates = 0;    // feature pairs found near each other
  std::uint64_t contacts = 0;              // pairs the response acted on
  std::uint64_t contact_fallbacks = 0;     // particles moved in impact zones
  double contact_seconds = 0.0;            // time in those passes (0 without a clock: set_clock)
  // Implicit methods (Stepping::method): their Newton iterations and linear algebra.
  std::uint64_t newton_iterations = 0;  // Newton updates over all implicit steps
  std::uint64_t newton_failures = 0;    // step attempts whose iteration did not converge (retried
                                        // as halves, or the cloth diverged)
  std::uint64_t contact_rounds = 0;     // steps solved again with the particles that the solution
                                        // put inside an obstacle held on its face
  std::uint64_t factorizations = 0;     // numerical factorisations of a step's matrix
  std::uint64_t linear_solves = 0;      // solves of a step's linear system
  std::uint64_t cg_iterations = 0;      // conjugate-gradient iterations of those solves (cg only)
  double linear_seconds = 0.0;          // time in assembly, factorisation and solves (0 without a clock)
};

struct Energy {
  double kinetic = 0.0;  // J, sum 1/2 m |v|^2
  double elastic = 0.0;  // J, sum over springs 1/2 k (L - L0)^2
  double gravity = 0.0;  // J, sum -m g . x
  double total() const { return kinetic + elastic + gravity; }
};

struct FrameReport {
  int substeps = 0;               // steps taken by the busiest cloth
  double dt = 0.0;                // s, last step size used
  bool substeps_capped = false;   // some cloth needed more than max_substeps steps (see Stepping)
  std::vector<ClothId> diverged;  // cloths found diverged during this frame
};

class Simulation {
 public:
  Simulation();
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // --- cloths ---
  ClothId add_cloth(const ClothSpec& spec);
  void reset_cloth(ClothId id, const ClothSpec& spec);  // rebuild in place, same id
  void remove_cloth(ClothId id);
  bool has_cloth(ClothId id) const;
  std::vector<ClothId> cloth_ids() const;
  const ClothSpec& spec(ClothId id) const;  // reflects every later parameter change
  const ClothModel& model(ClothId id) const;
  const Field3& positions(ClothId id) const;   // (n x 3), m
  const Field3& velocities(ClothId id) const;  // (n x 3), m/s
  // New positions and velocities of every lattice particle (a cut cloth's absent ones keep theirs).
  void set_state(ClothId id, const Field3& positions, const Field3& velocities);

  // The seed's per-spring material (a cloth given as a fabric leaves it: its mass then comes from
  // particle_mass or areal_density again).
  void set_material(ClothId id, const Material& material);
  // The cloth's elastic make-up and mass as the spec gives them: material, fabric, overrides,
  // particle_mass and areal_density (the spec must be valid for the cloth's lattice).
  void set_mechanics(ClothId id, const ClothSpec& spec);
  void set_forces(ClothId id, const ExternalForces& forces);
  void set_particle_mass(ClothId id, double mass);
  // Its surface for contact: thickness (unset: the default for its lattice) and self-contact.
  void set_surface(ClothId id, std::optional<double> thickness, bool self_collision);

  // --- pins and grabs ---
  void pin(ClothId id, int particle, const Vec3& position, const Vec3& velocity = Vec3::Zero());
  void pin_at_rest(ClothId id, int particle);                       // pin where it is now, at rest
  void pin_at_rest(ClothId id, const std::vector<int>& particles);  // all of them, in one rebuild
  void set_pin_preset(ClothId id, PinPreset preset);                // replaces all pins
  void unpin(ClothId id, int particle);
  void unpin_all(ClothId id);
  void grab(ClothId id, int particle, const Vec3& target);
  void release(ClothId id, int particle);
  const std::vector<Pin>& pins(ClothId id) const;  // sorted by particle

  // --- obstacles ---
  ObstacleId add_obstacle(const Obstacle& obstacle);
  void update_obstacle(ObstacleId id, const Obstacle& obstacle);
  void remove_obstacle(ObstacleId id);
  bool has_obstacle(ObstacleId id) const;
  const Obstacle& obstacle(ObstacleId id) const;
  std::vector<ObstacleId> obstacle_ids() const;

  // --- contact between cloth surfaces ---
  void set_cloth_contact(const ClothContact& contact);
  const ClothContact& cloth_contact() const;
  const ContactStats& contact_stats(ClothId id) const;  // of the last frame the cloth was stepped

  // --- time stepping ---
  void set_stepping(const Stepping& stepping);
  const Stepping& stepping() const;
  // Advances every awake cloth by `duration` seconds and moves the obstacles.
  FrameReport advance(double duration);
  double time() const;  // s
  // The current stable-step estimate of a cloth for the current method.
  const StabilityEstimate& stability(ClothId id) const;
  // Steps per frame of `duration` that the current settings give for this cloth.
  int substeps_for(ClothId id, double duration) const;

  // --- numerical health ---
  const ClothHealth& health(ClothId id) const;
  // Puts the cloth (positions, velocities, pins) back to the end of its last healthy frame and
  // clears the flag.
  void restore_last_good(ClothId id);
  void set_health_limits(const HealthLimits& limits);
  const HealthLimits& health_limits() const;

  // --- sleeping ---
  void set_sleep(const SleepSettings& settings);
  const SleepSettings& sleep_settings() const;
  bool asleep(ClothId id) const;
  void wake(ClothId id);

  // --- skipped work ---
  void set_skips(const Skips& skips);
  const Skips& skips() const;

  // --- measurements ---
  Energy energy(ClothId id) const;
  double max_strain(ClothId id) const;  // largest |L - L0| / L0 over structural springs
  Aabb cloth_bounds(ClothId id) const;
  const WorkCounters& counters() const;
  void reset_counters();

  // --- threads ---
  // Work is split across executor->concurrency() tasks for cloths of at least
  // min_parallel_particles particles. The executor must outlive the simulation or be reset.
  void set_executor(Executor* executor, int min_parallel_particles = 1024);
  // The clock that times the contact passes (ContactStats::seconds); null: none is timed. It must
  // outlive the simulation or be reset. No result depends on it.
  void set_clock(const Clock* clock);

  // --- snapshots: the whole simulated world, for restore; the run continues bit for bit ---
  struct Snapshot;
  std::shared_ptr<const Snapshot> snapshot() const;
  void restore(const Snapshot& snapshot);

 private:
  struct World;
  std::unique_ptr<World> m_world;
};

}  // namespace drape
