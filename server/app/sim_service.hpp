#pragma once
// The simulation thread of `drape serve`: a fixed frame rate with steady-clock pacing, the
// command queue drained between frames, and every outgoing message built once.
//
// Pacing: frame k after the clock (re)starts is due at t0 + k / rate, so rounding never
// accumulates into drift. Commands wake the thread and are applied at once (never during a
// frame); their effects appear in the next frame. A frame that ends after its successor was
// due is an overrun: it is counted and the schedule restarts from now, so a slow scene runs
// slower than real time (reported as realtime_factor) instead of bursting to catch up.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "run_log.hpp"
#include "served_world.hpp"
#include "server_link.hpp"

namespace drape {

struct ServiceOptions {
  double rate = 60.0;            // frames per second, also the simulated time per frame's inverse
  double stats_interval = 0.25;  // s of wall time between stats messages
  std::size_t max_queued_per_client = 256;
};

class SimService : public net::CommandSink {
 public:
  // The world must outlive the service; the thread owns it between start() and stop().
  SimService(ServedWorld& world, ServiceOptions options, net::ServerOutput& output);
  ~SimService() override;

  // Records every applied command and published frame (before start(); the recorder must
  // outlive the service).
  void set_recorder(RunRecorder* recorder) { m_recorder = recorder; }

  void start();
  void stop();  // joins the thread

  bool submit(net::ClientId client, protocol::Command command) override;
  void set_audience(const net::Audience& audience, bool refresh) override;
  std::string health_json() override;

 private:
  struct Queued {
    net::ClientId client;
    protocol::Command command;
  };
  using Clock = std::chrono::steady_clock;

  void run();
  bool apply_queued();                         // true if the world changed; sends the new state, then the replies
  void publish_world(std::uint32_t shown_at);  // index of the first frame showing this state
  void publish_frame();
  // Adds the frame just advanced's Newton work and rejected steps to the window.
  void note_step_work();
  void record_frame(bool advanced);
  void publish_stats(Clock::time_point now);
  void report_divergence(const std::vector<DivergenceReport>& reports);

  ServedWorld& m_world;
  ServiceOptions m_options;
  net::ServerOutput& m_output;
  std::thread m_thread;
  RunRecorder* m_recorder = nullptr;

  std::mutex m_mutex;  // guards the fields below it
  std::condition_variable m_wake;
  std::deque<Queued> m_queue;
  std::map<net::ClientId, std::size_t> m_queued_per_client;
  bool m_stop = false;
  net::Audience m_audience;
  bool m_refresh = false;
  nlohmann::json m_health;

  // Owned by the simulation thread.
  Clock::time_point m_started;
  std::uint64_t m_frames_advanced = 0;
  std::uint64_t m_overruns = 0;
  std::uint64_t m_divergences = 0;
  struct Window {
    Clock::time_point start;
    std::uint64_t frames = 0;
    double sim_time = 0.0;
    double step_seconds = 0.0;
    int max_substeps = 0;
    std::uint64_t newton_iterations = 0;  // implicit methods, over the window's frames
    std::uint64_t newton_failures = 0;
    std::uint64_t cg_iterations = 0;
    double linear_seconds = 0.0;
    std::uint64_t rejected_steps = 0;  // by the error control (dopri5; implicit with auto_dt)
  } m_window;
  WorkCounters m_last_counters;  // the simulation's counters after the last frame
};

}  // namespace drape
