#pragma once
// The simulated world behind Simulation: its cloths with their buffers, the obstacles and the
// settings, and the parts of a frame. Each part lives in a file of its own:
//   frame.cpp     the frame loop: contact groups, steps of each method, grabs and pins
//   health.cpp    what follows every step (obstacle contacts, the speed check) and every frame
//                 (strain, energy growth, the stable-step estimate kept honest)
//   sleep.cpp     cloths that stop moving go to sleep, and what wakes them
//   snapshot.cpp  the whole world saved and restored, bit for bit
//   simulation.cpp  the public interface: cloths, pins, obstacles, settings, measurements

#include <cassert>
#include <map>
#include <string>
#include <vector>

#include "cloth_contact.hpp"
#include "drape/core/simulation.hpp"
#include "implicit.hpp"
#include "measure.hpp"
#include "stepper.hpp"

namespace drape {

// Per-band results of the pass that follows every step.
struct BandResult {
  std::uint64_t tests = 0;  // particle-obstacle tests
  std::uint64_t contacts = 0;
  std::vector<std::pair<int, Vec3>> held;  // (particle, outward unit normal) of each obstacle contact
  Aabb box;
  double strain = 0.0;      // largest structural strain of the band's rows (per frame)
  detail::SpringLoad load;  // largest spring load of the band's particles (per frame, auto step only)
};

// The persistent state of one cloth: what a snapshot keeps.
struct ClothData {
  ClothSpec spec;
  ClothModel model;
  Field3 x, v;            // (n x 3) positions (m) and velocities (m/s)
  std::vector<Pin> pins;  // sorted by particle
  ClothHealth health;
  ContactStats contact;  // the last frame's cloth contacts
  bool touching = false;  // the last contact pass found candidates of it: the next contact interval is one step
  StabilityEstimate stability;
  double stability_strain = 0.0;  // the strain the estimate assumed
  Alignment stability_alignment;  // and the alignment
  detail::SpringLoad rest_load;   // max_spring_load of the rest lattice
  bool asleep = false;
  double calm_time = 0.0;      // s the cloth has been below the sleep speed
  double max_speed = 0.0;      // m/s after the last step
  Aabb sleep_box;              // bounds when it fell asleep
  Field3 good_x, good_v;       // state at the end of the last healthy frame
  std::vector<Pin> good_pins;  // and its pins
  double next_h = 0.0;         // s, the next step the error control proposes (dopri5; an implicit method
                               // with auto_dt), 0: start from the step cap
  detail::StepHistory history;  // BDF2: the state before the last step (h = 0: none)
};

struct ClothEntry {
  ClothId id = 0;
  ClothData data;
  detail::FreeSpans spans;
  detail::Workspace ws;
  detail::PatchTree tree;  // the lattice's patches for contact between cloth surfaces
  Field3 contact_start;    // (n x 3) positions at the start of the current contact interval, m
  std::vector<std::pair<int, Vec3>> held;  // the particles the last step's obstacle contacts pushed
                                           // out, with the outward unit normal, in particle order
  std::vector<BandResult> bands;
};

struct Simulation::Snapshot {
  std::map<ClothId, ClothData> cloths;
  std::map<ClothId, Field3> verlet_accel;  // velocity Verlet's carried accelerations, where valid
  std::map<ObstacleId, Obstacle> obstacles;
  ClothId next_cloth = 0;
  ObstacleId next_obstacle = 0;
  double time = 0.0;
  Stepping stepping;
  ClothContact cloth_contact;
};

struct Simulation::World {
  std::map<ClothId, ClothEntry> cloths;
  std::map<ObstacleId, Obstacle> obstacles;
  ClothId next_cloth = 0;
  ObstacleId next_obstacle = 0;
  double time = 0.0;
  Stepping stepping;
  ClothContact cloth_contact;
  HealthLimits limits;
  SleepSettings sleep;
  Skips skips;
  WorkCounters counters;
  Executor* executor = nullptr;
  const Clock* clock = nullptr;  // times the contact passes (null: none)
  int min_parallel_particles = 1024;
  // The obstacles at the time of the step being finished and at its start, and whether their
  // bounds miss the cloth's (capacity reserved).
  std::vector<Obstacle> placed, placed_before;
  std::vector<char> culled;
  detail::ContactSolver contact_solver;  // buffers of the cloth contact pass, reused
  std::vector<detail::ContactMember> contact_members;

  ClothEntry& cloth(ClothId id) {
    auto it = cloths.find(id);
    assert(it != cloths.end() && "unknown cloth id");
    return it->second;
  }
  const ClothEntry& cloth(ClothId id) const {
    auto it = cloths.find(id);
    assert(it != cloths.end() && "unknown cloth id");
    return it->second;
  }

  // --- buffers and estimates (simulation.cpp) ---
  int bands_for(const ClothModel& m) const;
  void reallocate(ClothEntry& e);
  void rebuild(ClothEntry& e);
  Alignment alignment_tolerance() const;
  Alignment alignment(const ClothData& d, const detail::SpringLoad& load) const;
  double step_cap(const ClothData& d) const;
  int substeps(const ClothData& d, double duration) const;

  // --- the frame loop (frame.cpp) ---
  FrameReport advance(double duration);
  std::vector<std::vector<ClothEntry*>> contact_groups(double duration);
  struct ClothFrame {
    int steps = 0;
    double last_dt = 0.0;  // s
    bool capped = false;   // more than max_substeps steps were needed
  };
  // Advances the cloths of one group through a frame; frames[k] is what member k did.
  void advance_group(const std::vector<ClothEntry*>& group, double duration, std::vector<ClothFrame>& frames);
  void step_fixed_group(const std::vector<ClothEntry*>& group, double duration, std::vector<ClothFrame>& frames);
  void step_dopri5_group(const std::vector<ClothEntry*>& group, double duration, std::vector<ClothFrame>& frames);
  // The steps of a group between two passes of contact between cloth surfaces (frame.cpp).
  struct ContactInterval {
    bool needed = false;  // some member's surface may touch itself or another member's
    bool open = false;
    double start = 0.0;   // s from the frame's start
    double budget = 0.0;  // s, the longest it may last
  };
  ContactInterval contact_interval(const std::vector<ClothEntry*>& group) const;
  void open_contact_interval(const std::vector<ClothEntry*>& group, const std::vector<char>& alive,
                             ContactInterval& interval, double t);
  // What follows a step of the whole group, which ends t_end s into the frame (at its end if
  // frame_end): obstacle contacts, the speed check and, when the contact interval is due, the
  // pass of contact between cloth surfaces; members found diverged leave `alive`.
  void finish_group_step(const std::vector<ClothEntry*>& group, std::vector<char>& alive, double h, double t_end,
                         bool frame_end, ContactInterval& interval);
  bool step_implicit(ClothEntry& e, double h, double t_start, double& h_next);
  bool hold_entered(ClothEntry& e);
  // An implicit step is solved again with the particles it put inside an obstacle held on its
  // face at most this many times, on a plane this far inside the face (m).
  static constexpr int kMostContactRounds = 2;
  static constexpr double kHoldDepth = 1e-9;
  std::vector<detail::ContactPlane> planes;  // the planes of the implicit step being taken
  std::vector<char> held_now;                // (n) whether a particle is on one of them
  detail::StepContext context(ClothEntry& e);
  static void steer_pins(ClothEntry& e, double h);
  static void move_pins(ClothData& d, double h);
  void keep_as_good(ClothEntry& e);

  // --- health (health.cpp) ---
  void resolve_obstacles(ClothEntry& e, double h, double t_end);
  void resolve_contacts(ClothEntry& e, double h, int r0, int r1, BandResult& r);
  void note_speeds(ClothEntry& e);
  bool check_step(ClothEntry& e, double t_end);
  bool check_speed(ClothData& d, double max_speed2, bool finite, double t_end);
  bool diverge(ClothData& d, double t_offset, std::string reason);
  bool conserves_energy(const ClothData& d) const;
  bool check_frame(ClothEntry& e, double duration, bool check_energy, double energy_before);

  // --- sleep (sleep.cpp) ---
  static void wake(ClothEntry& e);
  void wake_all();
  bool moving_obstacle_near(const Aabb& box, double duration) const;
  void update_sleep(ClothEntry& e, double duration);
};

}  // namespace drape
