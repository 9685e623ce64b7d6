#include "sim_service.hpp"

#include <ctime>

#include "frame_codec.hpp"

namespace drape {
namespace {

using nlohmann::json;

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

std::string reply_text(const json& id, const std::string& type, std::uint32_t frame, const Applied& applied) {
  json reply{{"type", "reply"}, {"id", id}, {"command", type}};
  if (applied.error) {
    reply["ok"] = false;
    reply["code"] = applied.error->code;
    reply["message"] = applied.error->message;
    if (!applied.error->field.empty()) reply["field"] = applied.error->field;
  } else {
    reply["ok"] = true;
    reply["frame"] = frame;
    for (const auto& [key, value] : applied.reply.items()) reply[key] = value;
  }
  return reply.dump();
}

}  // namespace

SimService::SimService(ServedWorld& world, ServiceOptions options, net::ServerOutput& output)
    : m_world(world), m_options(options), m_output(output) {}

SimService::~SimService() { stop(); }

void SimService::start() {
  m_started = Clock::now();
  m_window = Window{m_started};
  publish_world(m_world.frame());
  m_world.mark_all_moved();
  if (m_recorder)
    m_recorder->begin(m_options.rate, m_world.limits().max_particles, m_world.scene_name(), m_world.scene());
  publish_frame();
  record_frame(false);
  publish_stats(m_started);  // /health answers from the first request on
  m_thread = std::thread([this] { run(); });
}

void SimService::stop() {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_stop = true;
  }
  m_wake.notify_all();
  if (m_thread.joinable()) m_thread.join();
  if (m_recorder) m_recorder->flush();
}

bool SimService::submit(net::ClientId client, protocol::Command command) {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    std::size_t& queued = m_queued_per_client[client];
    if (queued >= m_options.max_queued_per_client) return false;
    ++queued;
    m_queue.push_back({client, std::move(command)});
  }
  m_wake.notify_one();
  return true;
}

void SimService::set_audience(const net::Audience& audience, bool refresh) {
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_audience = audience;
    m_refresh = m_refresh || refresh;
  }
  if (refresh) m_wake.notify_one();  // a paused world publishes the refresh at once
}

std::string SimService::health_json() {
  std::lock_guard<std::mutex> lock(m_mutex);
  json health = m_health;
  health["uptime"] = std::chrono::duration<double>(Clock::now() - m_started).count();
  health["clients"] = m_audience.clients;
  return health.dump();
}

void SimService::run() {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / m_options.rate));
  Clock::time_point t0 = Clock::now();  // the schedule's anchor: frame k is due at t0 + k period
  std::uint64_t k = 0;
  bool was_running = m_world.running();
  Clock::time_point next_stats =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(m_options.stats_interval));
  for (;;) {
    // Wait for the next frame's due time, applying commands as they arrive.
    bool changed = false;
    bool refresh = false;
    {
      std::unique_lock<std::mutex> lock(m_mutex);
      for (;;) {
        if (m_stop) return;
        if (!m_queue.empty()) {
          lock.unlock();
          changed = apply_queued() || changed;  // the state is sent at once, before the replies
          lock.lock();
          continue;
        }
        const Clock::time_point now = Clock::now();
        if (now >= next_stats) {
          lock.unlock();
          publish_stats(now);
          next_stats = now + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(m_options.stats_interval));
          lock.lock();
          continue;
        }
        const bool running = m_world.running();
        if (running && !was_running) t0 = now, k = 0;  // the clock restarts
        was_running = running;
        if (m_refresh) {  // the next frame carries every cloth
          m_refresh = false;
          refresh = true;
          m_world.mark_all_moved();
        }
        const Clock::time_point due = t0 + period * static_cast<long>(k + 1);
        if (!running && (changed || refresh)) break;  // publish at once
        if (running && now >= due) break;
        m_wake.wait_until(lock, running ? std::min(due, next_stats) : next_stats);
      }
    }

    // Every published frame has a new index: a change (or a joiner's refresh) while paused is
    // published at once as a frame that does not advance the clock.
    // (Applying the change, or taking the refresh, already marked every cloth for this frame.)
    if (!m_world.running()) {
      m_world.next_frame_index();
      publish_frame();
      record_frame(false);
      continue;
    }
    const Clock::time_point begin = Clock::now();
    const std::vector<DivergenceReport> diverged = m_world.advance(1.0 / m_options.rate);
    const Clock::time_point end = Clock::now();
    ++k;
    ++m_frames_advanced;
    m_window.frames += 1;
    m_window.sim_time += 1.0 / m_options.rate;
    m_window.step_seconds += std::chrono::duration<double>(end - begin).count();
    m_window.max_substeps = std::max(m_window.max_substeps, m_world.last_report().substeps);
    note_step_work();
    publish_frame();
    record_frame(true);
    if (!diverged.empty()) report_divergence(diverged);
    if (!m_world.running()) publish_world(m_world.frame());  // a step finished, or a divergence paused it
    // Already past the next frame's due time: count it and make the next frame due now.
    if (end > t0 + period * static_cast<long>(k + 1)) {
      ++m_overruns;
      t0 = end - period * static_cast<long>(k + 1);
    }
  }
}

bool SimService::apply_queued() {
  std::deque<Queued> batch;
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    batch.swap(m_queue);
    for (const Queued& q : batch)
      if (--m_queued_per_client[q.client] == 0) m_queued_per_client.erase(q.client);
  }
  bool changed = false;
  std::vector<std::pair<net::ClientId, std::string>> replies;
  for (Queued& q : batch) {
    Applied applied;
    try {
      applied = m_world.apply(q.command);
    } catch (const std::exception& e) {
      // Commands are checked before they get here; this is a defect, reported, not a crash.
      applied.error = protocol::ProtocolError{protocol::code::internal, std::string("internal error: ") + e.what(), ""};
    }
    if (m_recorder && !applied.error && q.command.type() != "get_state") {
      if (q.command.type() == "load_scene")  // the scene itself, so that the log needs no scene files
        m_recorder->load_scene(m_world.frame(), m_world.scene_name(), m_world.scene());
      else
        m_recorder->command(m_world.frame(), q.command.body);
    }
    if (applied.changed) m_world.mark_all_moved();
    changed = changed || applied.changed;
    // After a change (this command's or an earlier one's in the batch) the world shows from the
    // next frame; otherwise it is the current one.
    const std::uint32_t frame = changed ? m_world.frame() + 1 : m_world.frame();
    if (!q.command.id.is_null() || applied.error)
      replies.emplace_back(q.client, reply_text(q.command.id, q.command.type(), frame, applied));
  }
  // A client that has its reply has the state that reflects it (and so does any later joiner).
  if (changed) publish_world(m_world.frame() + 1);
  for (auto& [client, text] : replies) m_output.reply(client, std::move(text));
  return changed;
}

void SimService::publish_world(std::uint32_t shown_at) {
  net::WorldUpdate update;
  update.state = m_world.state_json(shown_at).dump();
  ServedWorld::TopologyChanges topology = m_world.take_topology_changes();
  update.topologies = std::move(topology.changed);
  update.removed = std::move(topology.removed);
  m_output.world_changed(std::move(update));
}

void SimService::note_step_work() {
  const WorkCounters& now = m_world.simulation().counters();
  // A world loaded since the last frame counts from zero again.
  const auto since = [](auto current, auto last) { return current >= last ? current - last : current; };
  m_window.newton_iterations += since(now.newton_iterations, m_last_counters.newton_iterations);
  m_window.newton_failures += since(now.newton_failures, m_last_counters.newton_failures);
  m_window.cg_iterations += since(now.cg_iterations, m_last_counters.cg_iterations);
  m_window.linear_seconds += since(now.linear_seconds, m_last_counters.linear_seconds);
  m_window.rejected_steps += since(now.rejected_steps, m_last_counters.rejected_steps);
  m_last_counters = now;
}

void SimService::publish_frame() {
  net::Audience audience;
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    audience = m_audience;
  }
  auto frames = std::make_shared<net::FrameSet>();
  frames->frame = m_world.frame();
  const Simulation& sim = m_world.simulation();
  // Nobody listening: nothing is encoded (a joiner's refresh sends every cloth).
  for (const ClothFrame& cloth : m_world.frame_cloths()) {
    protocol::FrameHeader header;
    header.version = protocol::kVersion;
    header.frame = m_world.frame();
    header.cloth = static_cast<std::uint32_t>(cloth.id);
    header.time = sim.time();
    header.flags = cloth.flags;
    if (audience.wants_f32) {
      header.encoding = protocol::Encoding::f32;
      frames->f32.emplace_back(cloth.id, std::string());
      protocol::encode_frame(header, *cloth.positions, frames->f32.back().second);
    }
    if (audience.wants_q16) {
      header.encoding = protocol::Encoding::q16;
      frames->q16.emplace_back(cloth.id, std::string());
      protocol::encode_frame(header, *cloth.positions, frames->q16.back().second);
    }
  }
  // Sent even when empty (nobody wants frames, or nothing moved): the network side keeps the
  // newest frame index for its replies.
  if (audience.clients > 0) m_output.frames(std::move(frames));
}

void SimService::record_frame(bool advanced) {
  if (m_recorder) m_recorder->frame(m_world.frame(), advanced, m_world.simulation());
}

void SimService::report_divergence(const std::vector<DivergenceReport>& reports) {
  for (const DivergenceReport& d : reports) {
    ++m_divergences;
    json event{{"type", "event"},
               {"event", "diverged"},
               {"cloth", d.cloth},
               {"frame", m_world.frame()},
               {"time", d.time},
               {"reason", d.reason},
               {"count", d.count},
               {"message", "cloth " + std::to_string(d.cloth) + " diverged at t = " + std::to_string(d.time) + " s (" +
                               d.reason + "); it was put back to its last good frame and the simulation paused"}};
    m_output.broadcast(event.dump());
  }
}

void SimService::publish_stats(Clock::time_point now) {
  const Simulation& sim = m_world.simulation();
  const double wall = std::chrono::duration<double>(now - m_window.start).count();
  const double frame_duration = 1.0 / m_options.rate;
  json cloths = json::array();
  bool any_diverged = false;
  for (ClothId id : sim.cloth_ids()) {
    const Energy e = sim.energy(id);
    const ClothHealth& health = sim.health(id);
    any_diverged = any_diverged || health.divergence_count > 0;
    const int substeps = sim.substeps_for(id, frame_duration);
    const ContactStats& contact = sim.contact_stats(id);
    cloths.push_back(
        {{"id", id},
         {"particles", sim.model(id).present_count()},
         {"substeps", substeps},
         {"dt", frame_duration / substeps},
         {"stable_dt", sim.stability(id).stable_dt},
         {"energy", {{"kinetic", e.kinetic}, {"elastic", e.elastic}, {"gravity", e.gravity}, {"total", e.total()}}},
         {"max_strain", sim.max_strain(id)},
         {"asleep", sim.asleep(id)},
         {"divergence_count", health.divergence_count},
         {"contact",
          {{"candidates", contact.candidates},
           {"contacts", contact.contacts},
           {"fallbacks", contact.fallbacks},
           {"failures", contact.failures},
           {"ms", 1e3 * contact.seconds}}}});
  }
  net::Audience audience;
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    audience = m_audience;
  }
  const double frames = static_cast<double>(m_window.frames);
  json stats{{"type", "stats"},
             {"frame", m_world.frame()},
             {"time", sim.time()},
             {"paused", m_world.paused()},
             {"rate", m_options.rate},
             {"fps", wall > 0 ? frames / wall : 0.0},
             {"realtime_factor", wall > 0 ? m_window.sim_time / wall : 0.0},
             {"step_ms", frames > 0 ? 1e3 * m_window.step_seconds / frames : 0.0},
             {"substeps", m_window.max_substeps},
             {"rejected_steps", m_window.rejected_steps},
             {"newton",
              {{"iterations", frames > 0 ? static_cast<double>(m_window.newton_iterations) / frames : 0.0},
               {"failures", m_window.newton_failures},
               {"cg_iterations", frames > 0 ? static_cast<double>(m_window.cg_iterations) / frames : 0.0},
               {"solve_ms", frames > 0 ? 1e3 * m_window.linear_seconds / frames : 0.0}}},
             {"overruns", m_overruns},
             {"particles", m_world.present_particle_count()},
             {"clients", audience.clients},
             {"lagging_clients", audience.lagging},
             {"send_buffered_bytes", audience.buffered_bytes},
             {"divergences", m_divergences},
             {"cpu", {{"sim_thread", thread_cpu_seconds()}, {"process", process_cpu_seconds()}}},
             {"cloths", std::move(cloths)}};
  m_output.broadcast(stats.dump());
  json health{{"status", "ok"},
              {"frame", m_world.frame()},
              {"time", sim.time()},
              {"fps", stats["fps"]},
              {"realtime_factor", stats["realtime_factor"]},
              {"paused", m_world.paused()},
              {"particles", m_world.present_particle_count()},
              {"overruns", m_overruns},
              {"divergences", m_divergences},
              {"diverged", any_diverged}};
  {
    std::lock_guard<std::mutex> lock(m_mutex);
    m_health = std::move(health);
  }
  m_window = Window{now};
}

}  // namespace drape
