// The stream suite: the network path of a real `drape serve` process.
//
// The server runs as a child process (this same binary: `drape serve --no-web --port 0 --scene FILE --rate R
// --max-clients 100`, the port read from its first line of output) on a scene of one n x n
// cloth that keeps moving and is cheap to step, so that the simulation does not dominate. All
// clients share one ClientEndpoint (one io thread) in this process, on the same machine.
//
// Throughput, for each cloth size, client count and encoding: every client subscribes at the
// full rate and only counts its frames. After a warm-up, a window of whole stats intervals is
// measured between two stats messages that a monitor client (subscribed with frames: false, so
// that nothing delays its stats) receives:
//   fps/client   frames each client received per second of the window (min and median)
//   MB/s         payload bytes delivered to all clients per second (1 MB = 1e6 bytes)
//   srv CPU      the server's process CPU time over the window (stats.cpu.process), as % of one
//                core, in total and per client; "net" leaves out the simulation thread
//                (stats.cpu.sim_thread), which steps and also encodes the frames: what remains
//                is the network thread's cost of queueing and sending
//   srv fps      the frame rate the server itself reports in its stats (mean and min)
//   lag          lagging notices ({"lagging": true}) the clients received in the window, and the
//                most lagging clients one stats message reported
//   RSS          the server's resident memory at the end of the window
//   bench CPU    this process's CPU time over the window (mostly the io thread), % of one core
//   other CPU    the rest of the machine's busy time (/proc/stat) over the window, % of one core:
//                other programs, and kernel work charged to no process; a large value means the
//                row was measured on a busy machine
//
// Command-to-effect latency, for each cloth size, client count (the probe included) and
// encoding: the probe sends set_params (a faint wind alternating in direction), and the
// reply's "frame" F is the first frame that reflects it; the latency is the arrival of the
// probe's first binary frame with index >= F minus the send time. Probes are spaced by waiting
// for frame F + 2 of the previous one (about 33 ms at 60 fps), and each is then sent at its own
// offset into the frame period after that frame's arrival (a golden-ratio sequence), so that
// the samples cover every phase of the server's frame clock rather than always the moment just
// after a frame. "reply" is the round trip of the reply itself; "other CPU" is as above, over
// the whole case.
//
//
// The checks are on what must hold at any speed (every client receives frames, every probe's
// effect is seen, no divergence, a clean exit on SIGTERM), never on a rate or a latency.

#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "suites.hpp"
#include "ws_client.hpp"

namespace drape::bench {
namespace {

using nlohmann::json;
using net::ClientEndpoint;
using net::Clock;
using net::Received;
using net::WsClient;
using Ms = std::chrono::milliseconds;

constexpr int kMaxClients = 100;                        // --max-clients of the server
constexpr Ms kStartTimeout{10000};                      // for the server to print its port and listen
constexpr Ms kStopTimeout{10000};                       // for the server to exit after SIGTERM
constexpr Ms kPollInterval{10};                         // between connect attempts and exit checks
constexpr Ms kOpenTimeout{10000};                       // for one client's handshake
constexpr Ms kReplyTimeout{10000};                      // for a reply
constexpr Ms kStatsTimeout{3000};                       // for the next stats message (sent every 0.25 s)
constexpr Ms kProbeFrameTimeout{5000};                  // for the frame that reflects a probe
constexpr std::size_t kRecordedFrames = 512;            // arrivals the latency probe remembers
constexpr double kProbeWind = 0.5;                      // m/s, the probe's wind speed
constexpr double kProbeWindCoefficient = 0.001;         // N*s/m per particle: a faint push
constexpr double kGoldenFraction = 0.6180339887498949;  // spreads the probes' phases evenly

// What a run measures: full, or --quick (1 s windows, 30 latency samples, up to 10 clients).
struct Options {
  std::string drape;     // this binary
  double seconds = 3.0;  // s, measured window
  double warmup = 1.0;   // s, before each window
  int latency_samples = 200;
  double rate = 60.0;  // frames/s, the server's --rate
  std::vector<int> clients{1, 10, 50};
  std::vector<int> latency_clients{1, 10};
  std::vector<int> sizes{64, 256};
};

// --- the scene ---

// One n x n cloth, 2 m x 2 m, held along one edge and released from the horizontal: it swings
// for minutes. Heavy particles (0.2 kg) give a stable step of 7.5 ms, and symplectic Euler with
// dt up to a whole frame (auto_dt keeps it under 0.8 of that estimate) takes three steps per
// frame at 60 fps: about 3 ms per frame at n = 256 on one core. Gravity is weak (0.2 m/s^2)
// so that the pinned edge's springs stay below the divergence limit (strain 10) at n = 256,
// where a 256-particle column hanging from one spring stretches by about 16 * m * g (canvas):
// two top corners and full gravity diverge within a second. Sleeping is off, so every frame
// carries the cloth; self-contact is off, so that the simulation stays cheap as it swings.
json scene_json(int n) {
  return json{{"name", "stream_" + std::to_string(n)},
              {"description", "stream benchmark: a swinging cloth"},
              {"sleep", false},
              {"integrator", {{"method", "symplectic_euler"}, {"dt", 1.0 / 60.0}}},
              {"cloths",
               {{{"name", "stream"},
                 {"nx", n},
                 {"ny", n},
                 {"width", 2},
                 {"height", 2},
                 {"particle_mass", 0.2},
                 {"gravity", {0, -0.2, 0}},
                 {"material", "canvas"},
                 {"pins", "top_edge"},
                 {"self_collision", false},
                 {"origin", {-1, 0, 0}},
                 {"u_axis", {1, 0, 0}},
                 {"v_axis", {0, 0, 1}}}}}};
}

// --- the server process ---

class ServerProcess {
 public:
  ServerProcess(const std::string& binary, const std::string& scene_file, double rate) {
    std::vector<std::string> args{binary,
                                  "serve",
                                  "--no-web",
                                  "--port",
                                  "0",
                                  "--scene",
                                  scene_file,
                                  "--rate",
                                  fmt(rate),
                                  "--max-clients",
                                  std::to_string(kMaxClients)};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int out[2];
    if (::pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
    const int error = ::posix_spawn(&m_pid, binary.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    m_out = out[0];
    if (error != 0) {
      ::close(m_out);
      throw std::runtime_error("cannot run " + binary + ": " + std::strerror(error));
    }
    try {
      m_first_line = read_line(Clock::now() + kStartTimeout);
      const std::size_t at = m_first_line.find("http://");
      const std::size_t colon = at == std::string::npos ? at : m_first_line.find(':', at + 7);
      if (colon == std::string::npos) throw std::runtime_error("unexpected first line: " + m_first_line);
      m_port = static_cast<std::uint16_t>(std::strtoul(m_first_line.c_str() + colon + 1, nullptr, 10));
      wait_listening(Clock::now() + kStartTimeout);
    } catch (...) {
      stop();
      throw;
    }
  }
  ~ServerProcess() { stop(); }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  std::uint16_t port() const { return m_port; }
  const std::string& first_line() const { return m_first_line; }

  // Resident memory, MiB (VmRSS of /proc/PID/status); 0 if unknown.
  double rss_mib() const {
    std::ifstream in("/proc/" + std::to_string(m_pid) + "/status");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("VmRSS:", 0) == 0) return std::strtod(line.c_str() + 6, nullptr) / 1024.0;
    return 0.0;
  }

  // User and system CPU time, s (/proc/PID/stat); 0 if unknown.
  double cpu_seconds() const {
    std::ifstream in("/proc/" + std::to_string(m_pid) + "/stat");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::size_t end = text.rfind(')');
    if (end == std::string::npos) return 0.0;
    std::istringstream fields(text.substr(end + 2));
    std::string field;
    double ticks = 0.0;
    for (int k = 3; k <= 15 && fields >> field; ++k)  // fields 14 and 15: utime and stime
      if (k >= 14) ticks += std::strtod(field.c_str(), nullptr);
    return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK));
  }

  // SIGTERM, then waits for the exit (SIGKILL after kStopTimeout). Returns the exit status.
  int stop() {
    if (m_pid <= 0) return m_status;
    ::kill(m_pid, SIGTERM);
    const Clock::time_point deadline = Clock::now() + kStopTimeout;
    int status = 0;
    for (;;) {
      const pid_t r = ::waitpid(m_pid, &status, WNOHANG);
      if (r == m_pid || (r < 0 && errno != EINTR)) break;
      if (Clock::now() >= deadline) {
        std::fprintf(stderr, "drape bench stream: the server did not exit on SIGTERM; killing it\n");
        ::kill(m_pid, SIGKILL);
        ::waitpid(m_pid, &status, 0);
        break;
      }
      std::this_thread::sleep_for(kPollInterval);
    }
    m_status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    m_pid = -1;
    ::close(m_out);
    return m_status;
  }

 private:
  static std::string fmt(double x) {
    std::ostringstream s;
    s << x;
    return s.str();
  }

  std::string read_line(Clock::time_point deadline) {
    std::string line;
    for (;;) {
      const auto left = std::chrono::duration_cast<Ms>(deadline - Clock::now()).count();
      if (left <= 0) throw std::runtime_error("the server printed no first line in time");
      pollfd p{m_out, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      char c = 0;
      const ssize_t n = ::read(m_out, &c, 1);
      if (n == 0) throw std::runtime_error("the server exited before it listened");
      if (n < 0) continue;
      if (c == '\n') return line;
      line.push_back(c);
    }
  }

  void wait_listening(Clock::time_point deadline) const {
    for (;;) {
      const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
      sockaddr_in address{};
      address.sin_family = AF_INET;
      address.sin_port = htons(m_port);
      address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      const bool ok = ::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
      ::close(fd);
      if (ok) return;
      if (Clock::now() >= deadline) throw std::runtime_error("the server does not accept connections");
      std::this_thread::sleep_for(kPollInterval);
    }
  }

  pid_t m_pid = -1;
  int m_out = -1;
  int m_status = 0;
  std::uint16_t m_port = 0;
  std::string m_first_line;
};

// --- helpers ---

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
double millis(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

double cpu_seconds() {  // this process, s
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Busy time of the whole machine, summed over its cores, s: /proc/stat's user, nice, system,
// irq, softirq and steal.
double machine_busy_seconds() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  double v[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // user nice system idle iowait irq softirq steal, ticks
  in >> cpu;
  for (double& x : v) in >> x;
  return (v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// What the machine spent on everything but the server and this process since construction.
class OtherCpu {
 public:
  explicit OtherCpu(const ServerProcess& server)
      : m_server(server),
        m_start(Clock::now()),
        m_machine(machine_busy_seconds()),
        m_server_cpu(server.cpu_seconds()),
        m_bench(cpu_seconds()) {}

  double percent() const {  // % of one core
    const double wall = seconds(Clock::now() - m_start);
    const double other =
        (machine_busy_seconds() - m_machine) - (m_server.cpu_seconds() - m_server_cpu) - (cpu_seconds() - m_bench);
    return wall > 0 ? std::max(0.0, 100.0 * other / wall) : 0.0;
  }

 private:
  const ServerProcess& m_server;
  Clock::time_point m_start;
  double m_machine, m_server_cpu, m_bench;  // s
};

// Nearest-rank percentile, p in (0, 1]; NaN for no values.
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  return v[std::min(std::max<std::size_t>(rank, 1), v.size()) - 1];
}

bool is_type(const Received& r, const char* type) {
  return !r.binary && r.data.find(std::string("\"type\":\"") + type + "\"") != std::string::npos;
}

json subscribe_command(double rate, const std::string& encoding, bool frames) {
  return json{{"type", "subscribe"}, {"rate", rate}, {"encoding", encoding}, {"frames", frames}};
}

void require_ok(const std::optional<json>& reply, const char* what) {
  if (!reply) throw std::runtime_error(std::string(what) + ": no reply");
  if (!reply->value("ok", false)) throw std::runtime_error(std::string(what) + ": " + reply->dump());
}

struct Stats {
  Clock::time_point at;      // arrival at the monitor
  double cpu_process = 0.0;  // s
  double cpu_sim = 0.0;      // s
  double fps = 0.0;          // frames/s over the stats interval
  int lagging_clients = 0;
  int divergences = 0;
  bool paused = false;
};

Stats next_stats(WsClient& monitor) {
  std::optional<Received> r = monitor.wait_for([](const Received& m) { return is_type(m, "stats"); }, kStatsTimeout);
  if (!r) throw std::runtime_error("no stats message from the server");
  const json j = json::parse(r->data);
  Stats s;
  s.at = r->at;
  s.cpu_process = j["cpu"]["process"].get<double>();
  s.cpu_sim = j["cpu"]["sim_thread"].get<double>();
  s.fps = j["fps"].get<double>();
  s.lagging_clients = j["lagging_clients"].get<int>();
  s.divergences = j["divergences"].get<int>();
  s.paused = j["paused"].get<bool>();
  return s;
}

std::vector<std::unique_ptr<WsClient>> connect_clients(ClientEndpoint& endpoint, std::uint16_t port, int count) {
  std::vector<std::unique_ptr<WsClient>> clients;
  for (int i = 0; i < count; ++i) {
    clients.push_back(std::make_unique<WsClient>(endpoint, "127.0.0.1", port));
    clients.back()->set_keep_frames(false);
  }
  for (auto& c : clients) {
    if (!c->wait_open(kOpenTimeout)) throw std::runtime_error("a client could not connect");
    if (!c->wait_json("hello", kReplyTimeout)) throw std::runtime_error("a client got no hello");
  }
  return clients;
}

// Closes every client first, so that their closing handshakes overlap, then destroys them.
void disconnect(std::vector<std::unique_ptr<WsClient>>& clients) {
  for (auto& c : clients) c->close();
  clients.clear();
}

// --- throughput ---

struct ThroughputRow {
  int n = 0;
  std::string encoding;
  int clients = 0;
  std::size_t frame_bytes = 0;
  double fps_min = 0, fps_median = 0;  // frames/s per client
  double mb_per_s = 0;                 // 1e6 bytes/s, all clients
  double cpu_pct = 0, cpu_pct_per_client = 0, net_pct_per_client = 0;
  double server_fps_mean = 0, server_fps_min = 0;
  int lagging_notices = 0, lagging_clients_max = 0;
  double rss_mib = 0;
  double bench_cpu_pct = 0;
  double other_cpu_pct = 0;
  double window = 0;  // s
  int divergences = 0;  // as the server's stats counted them by the end of the window
  bool paused = false;
};

ThroughputRow measure_throughput(ClientEndpoint& endpoint, ServerProcess& server, WsClient& monitor, int n,
                                 int count, const std::string& encoding, const Options& o) {
  auto clients = connect_clients(endpoint, server.port(), count);
  for (auto& c : clients) require_ok(c->request(subscribe_command(o.rate, encoding, true), kReplyTimeout), "subscribe");
  // Warm up over whole stats intervals.
  monitor.take_all();
  const Clock::time_point warm_start = Clock::now();
  while (seconds(Clock::now() - warm_start) < o.warmup) next_stats(monitor);
  for (auto& c : clients) c->take_all();  // topology, state and stats of the warm-up

  const Stats first = next_stats(monitor);
  const Clock::time_point t0 = Clock::now();
  const double bench0 = cpu_seconds();
  const OtherCpu other(server);
  std::vector<std::uint64_t> frames0, bytes0;
  for (auto& c : clients) frames0.push_back(c->frames_received()), bytes0.push_back(c->bytes_received());
  std::vector<Stats> window;
  do window.push_back(next_stats(monitor));
  while (seconds(window.back().at - first.at) < o.seconds);
  const Clock::time_point t1 = Clock::now();
  const double bench1 = cpu_seconds();
  const double other_pct = other.percent();

  ThroughputRow row;
  row.n = n;
  row.encoding = encoding;
  row.clients = count;
  row.frame_bytes = protocol::frame_bytes(*protocol::parse_encoding(encoding), static_cast<std::size_t>(n) * n);
  row.window = seconds(t1 - t0);
  std::vector<double> fps;
  std::uint64_t bytes = 0;
  for (std::size_t i = 0; i < clients.size(); ++i) {
    fps.push_back(static_cast<double>(clients[i]->frames_received() - frames0[i]) / row.window);
    bytes += clients[i]->bytes_received() - bytes0[i];
  }
  row.fps_min = *std::min_element(fps.begin(), fps.end());
  row.fps_median = percentile(fps, 0.5);
  row.mb_per_s = static_cast<double>(bytes) / row.window / 1e6;
  const Stats& last = window.back();
  const double wall = seconds(last.at - first.at);
  row.cpu_pct = 100.0 * (last.cpu_process - first.cpu_process) / wall;
  row.cpu_pct_per_client = row.cpu_pct / count;
  row.net_pct_per_client =
      100.0 * ((last.cpu_process - first.cpu_process) - (last.cpu_sim - first.cpu_sim)) / wall / count;
  row.server_fps_min = window.front().fps;
  for (const Stats& s : window) {
    row.server_fps_mean += s.fps / static_cast<double>(window.size());
    row.server_fps_min = std::min(row.server_fps_min, s.fps);
    row.lagging_clients_max = std::max(row.lagging_clients_max, s.lagging_clients);
    row.divergences = std::max(row.divergences, s.divergences);
    row.paused = row.paused || s.paused;
  }
  for (auto& c : clients)
    for (const Received& r : c->take_all())
      if (is_type(r, "lagging") && json::parse(r.data).value("lagging", false)) ++row.lagging_notices;
  row.rss_mib = server.rss_mib();
  row.bench_cpu_pct = 100.0 * (bench1 - bench0) / row.window;
  row.other_cpu_pct = other_pct;
  disconnect(clients);
  return row;
}

// --- latency ---

// Arrival times of the probe's frames, recorded on the io thread.
class FrameRecorder {
 public:
  void add(std::uint32_t frame, Clock::time_point at) {
    {
      std::lock_guard<std::mutex> lock(m_mutex);
      m_arrivals.emplace_back(frame, at);
      if (m_arrivals.size() > kRecordedFrames) m_arrivals.pop_front();
    }
    m_cv.notify_all();
  }
  // The arrival of the first recorded frame with index >= frame, waiting for it up to timeout.
  std::optional<Clock::time_point> wait_at_least(std::uint32_t frame, Ms timeout) {
    std::optional<Clock::time_point> found;
    std::unique_lock<std::mutex> lock(m_mutex);
    m_cv.wait_for(lock, timeout, [&] {
      for (const auto& [index, at] : m_arrivals)
        if (index >= frame) return found = at, true;
      return false;
    });
    return found;
  }

 private:
  std::mutex m_mutex;
  std::condition_variable m_cv;
  std::deque<std::pair<std::uint32_t, Clock::time_point>> m_arrivals;
};

struct LatencyRow {
  int n = 0;
  std::string encoding;
  int clients = 0;  // the probe included
  int samples = 0;
  int failures = 0;
  double p50 = 0, p99 = 0, max = 0;  // ms, command to effect
  double reply_p50 = 0;              // ms, command to reply
  double other_cpu_pct = 0;
};

LatencyRow measure_latency(ClientEndpoint& endpoint, ServerProcess& server, int n, int count,
                           const std::string& encoding, const Options& o) {
  auto others = connect_clients(endpoint, server.port(), count - 1);
  for (auto& c : others) require_ok(c->request(subscribe_command(o.rate, encoding, true), kReplyTimeout), "subscribe");
  WsClient probe(endpoint, "127.0.0.1", server.port());
  probe.set_keep_frames(false);
  FrameRecorder recorder;
  probe.on_frame([&recorder](const protocol::FrameHeader& h, Clock::time_point at) { recorder.add(h.frame, at); });
  if (!probe.wait_open(kOpenTimeout)) throw std::runtime_error("the probe could not connect");
  const std::optional<json> subscribed = probe.request(subscribe_command(o.rate, encoding, true), kReplyTimeout);
  require_ok(subscribed, "subscribe");
  // Warm up: wait for the frames of the first second.
  std::uint32_t next = (*subscribed)["frame"].get<std::uint32_t>() + static_cast<std::uint32_t>(o.rate * o.warmup);
  if (!recorder.wait_at_least(next, kProbeFrameTimeout)) throw std::runtime_error("the probe receives no frames");

  const std::chrono::duration<double> period(1.0 / o.rate);
  std::vector<double> latency, reply;
  const OtherCpu other(server);
  LatencyRow row;
  row.n = n;
  row.encoding = encoding;
  row.clients = count;
  for (int i = 0; i < o.latency_samples; ++i) {
    // Spacing: two frames after the previous probe's, then this probe's phase offset.
    const std::optional<Clock::time_point> spaced = recorder.wait_at_least(next, kProbeFrameTimeout);
    probe.take_all();
    for (auto& c : others) c->take_all();
    const double wind = i % 2 == 0 ? kProbeWind : -kProbeWind;
    const json command{
        {"type", "set_params"},
        {"wind", {{"model", "viscous"}, {"velocity", {0, 0, wind}}, {"coefficient", kProbeWindCoefficient}}}};
    const double phase = std::fmod(kGoldenFraction * i, 1.0);  // of a frame period
    if (spaced) std::this_thread::sleep_until(*spaced + std::chrono::duration_cast<Clock::duration>(period * phase));
    const Clock::time_point sent = Clock::now();
    const std::optional<json> answer = probe.request(command, kReplyTimeout);
    const Clock::time_point replied = Clock::now();
    if (!answer || !answer->value("ok", false)) {
      ++row.failures;
      continue;
    }
    const auto frame = (*answer)["frame"].get<std::uint32_t>();
    const std::optional<Clock::time_point> effect = recorder.wait_at_least(frame, kProbeFrameTimeout);
    if (!effect) {
      ++row.failures;
      continue;
    }
    latency.push_back(millis(*effect - sent));
    reply.push_back(millis(replied - sent));
    next = frame + 2;
  }
  probe.on_frame(nullptr);
  row.other_cpu_pct = other.percent();
  row.samples = static_cast<int>(latency.size());
  row.p50 = percentile(latency, 0.5);
  row.p99 = percentile(latency, 0.99);
  row.max = latency.empty() ? std::nan("") : *std::max_element(latency.begin(), latency.end());
  row.reply_p50 = percentile(reply, 0.5);
  probe.close();
  disconnect(others);
  return row;
}

// --- the suite ---

std::string size_name(int n) { return std::to_string(n) + "x" + std::to_string(n); }
std::string case_name(int n, const std::string& encoding, int clients) {
  return size_name(n) + " " + encoding + ", " + std::to_string(clients) + (clients == 1 ? " client" : " clients");
}

// Writes the scene of n x n to a file of dir and returns its path.
std::string write_scene(const std::filesystem::path& dir, int n) {
  const std::filesystem::path file = dir / ("stream_" + std::to_string(n) + ".json");
  std::ofstream(file) << scene_json(n).dump(2) << "\n";
  return file.string();
}

void run_cases(const Options& o, const BenchOptions& bo, Table& throughput, Table& latency, SuiteResult& result) {
  namespace fs = std::filesystem;
  std::string dir_template = (fs::temp_directory_path() / "drape_bench_stream.XXXXXX").string();
  if (::mkdtemp(dir_template.data()) == nullptr) throw std::runtime_error("cannot make a temporary directory");
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } cleanup{dir_template};
  ClientEndpoint endpoint;
  const std::vector<std::string> encodings{"f32", "q16"};
  for (int n : o.sizes) {
    ServerProcess server(o.drape, write_scene(cleanup.dir, n), o.rate);
    progress(bo, "stream: %s", server.first_line().c_str());
    {
      WsClient monitor(endpoint, "127.0.0.1", server.port());
      if (!monitor.wait_open(kOpenTimeout)) throw std::runtime_error("the monitor could not connect");
      require_ok(monitor.request(subscribe_command(o.rate, "f32", false), kReplyTimeout), "subscribe");
      for (int count : o.clients) {
        for (const std::string& encoding : encodings) {
          progress(bo, "stream: throughput, %s %s, %d clients", size_name(n).c_str(), encoding.c_str(), count);
          const ThroughputRow r = measure_throughput(endpoint, server, monitor, n, count, encoding, o);
          throughput.add({size_name(n), r.encoding, static_cast<long>(r.clients), static_cast<long>(r.frame_bytes),
                          r.fps_min, r.fps_median, r.mb_per_s, r.cpu_pct, r.cpu_pct_per_client,
                          r.net_pct_per_client, r.server_fps_mean, r.server_fps_min,
                          static_cast<long>(r.lagging_notices), static_cast<long>(r.lagging_clients_max), r.rss_mib,
                          r.other_cpu_pct});
          const std::string name = case_name(n, encoding, count);
          result.check(name + ": every client receives frames", r.fps_min > 0.0,
                       "fewest frames/s of a client: " + format_number(r.fps_min, 3));
          result.check(name + ": the cloth runs", r.divergences == 0 && !r.paused,
                       std::to_string(r.divergences) + " divergences" + (r.paused ? ", paused" : ""));
          if (n == 256 && count == 10) {
            result.figures["frames_per_s_256_to_10_clients"][encoding] = r.fps_min;
          }
        }
      }
    }
    for (int count : o.latency_clients) {
      for (const std::string& encoding : encodings) {
        progress(bo, "stream: latency, %s %s, %d clients", size_name(n).c_str(), encoding.c_str(), count);
        const LatencyRow r = measure_latency(endpoint, server, n, count, encoding, o);
        latency.add({size_name(n), r.encoding, static_cast<long>(r.clients), static_cast<long>(r.samples),
                     static_cast<long>(r.failures), r.p50, r.p99, r.max, r.reply_p50, r.other_cpu_pct});
        result.check(case_name(n, encoding, count) + ": every command's effect is seen",
                     r.failures == 0 && r.samples == o.latency_samples,
                     std::to_string(r.samples) + " of " + std::to_string(o.latency_samples) + " probes");
        if (n == 256 && count == 10) result.figures["latency_p99_ms_256_10_clients"][encoding] = r.p99;
      }
    }
    const int status = server.stop();
    result.check(size_name(n) + ": the server exits cleanly on SIGTERM", status == 0,
                 "exit status " + std::to_string(status));
  }
}

}  // namespace

SuiteResult stream_suite(const BenchOptions& bo) {
  SuiteResult result;
  Options o;
  std::error_code ec;
  o.drape = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (bo.quick) {
    o.seconds = 1.0;
    o.warmup = 0.5;
    o.latency_samples = 30;
    o.clients = {1, 10};
  }
  ::signal(SIGPIPE, SIG_IGN);
  Table throughput("stream_throughput",
                   "stream: frames to every client subscribed at 60 frames/s (fps per client over a " +
                       format_number(o.seconds, 2) + " s window; CPU in % of one core)",
                   {{"cloth"},
                    {"encoding"},
                    {"clients"},
                    {"frame_bytes"},
                    {"fps_min", 3},
                    {"fps_median", 3},
                    {"MB_per_s", 3},
                    {"server_cpu_percent", 3},
                    {"cpu_percent_per_client", 3},
                    {"net_cpu_percent_per_client", 3},
                    {"server_fps_mean", 3},
                    {"server_fps_min", 3},
                    {"lagging_notices"},
                    {"lagging_clients_max"},
                    {"server_rss_MiB", 3},
                    {"other_cpu_percent", 3}});
  Table latency("stream_latency",
                "stream: command-to-effect latency, set_params to the first frame that reflects it, at the probe (ms)",
                {{"cloth"},
                 {"encoding"},
                 {"clients"},
                 {"samples"},
                 {"failures"},
                 {"p50_ms", 3},
                 {"p99_ms", 3},
                 {"max_ms", 3},
                 {"reply_p50_ms", 3},
                 {"other_cpu_percent", 3}});
  try {
    if (ec) throw std::runtime_error("cannot find this binary: " + ec.message());
    run_cases(o, bo, throughput, latency, result);
  } catch (const std::exception& e) {
    result.check("the stream cases run", false, e.what());
  }
  result.tables.push_back(std::move(throughput));
  result.tables.push_back(std::move(latency));
  return result;
}

}  // namespace drape::bench
