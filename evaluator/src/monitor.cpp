#include "navsafe/evaluator/monitor.h"

#include <httplib.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "navsafe/evaluator/json.h"

namespace navsafe {
namespace eval {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The page's JSON (nlohmann-json, members in the order written). Non-finite
// numbers are written as null; bytes of a name that are not UTF-8 (a foreign
// server id) become U+FFFD instead of an exception.
using Json = nlohmann::ordered_json;

std::string Dump(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

double SteadyNow() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// Prometheus label value escaping (backslash, quote, newline).
std::string Lbl(const std::string& v) {
  std::string o;
  for (char c : v) {
    if (c == '\\')
      o += "\\\\";
    else if (c == '"')
      o += "\\\"";
    else if (c == '\n')
      o += "\\n";
    else
      o.push_back(c);
  }
  return o;
}
std::string PNum(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}
void Head(std::ostringstream& o, const char* name, const char* type, const char* help) {
  o << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n";
}

}  // namespace

MonitorState::MonitorState(MonitorConfig cfg) : cfg_(std::move(cfg)) {
  if (!cfg_.now) cfg_.now = SteadyNow;
}

void MonitorState::OnEpisodeStart(const EpisodeKey& key, const EpisodeInfo& info) {
  std::lock_guard<std::mutex> l(mu_);
  infos_[key] = info;
  // Bound the table: episodes that never ended (lost servers) age out.
  if (infos_.size() > 4096) infos_.erase(infos_.begin());
}

void MonitorState::OnSample(const EpisodeKey& key, const WorldSample& s) {
  const double now = cfg_.now();
  std::lock_guard<std::mutex> l(mu_);
  ServerStats& st = servers_[key.server];
  ++st.samples;
  if (st.history.empty() || now - st.history.back().first >= 0.25) {
    st.history.emplace_back(now, st.samples);
    while (st.history.size() > 2 && now - st.history[1].first > cfg_.rate_window_s)
      st.history.pop_front();
  }
  // Focus: stay on one env while it is active (2 s), then follow the newest.
  const bool same_env = has_focus_ && key.server == focus_.server && key.env == focus_.env;
  if (!has_focus_ || same_env || now - focus_last_t_ > 2.0) {
    has_focus_ = true;
    focus_ = key;
    focus_last_t_ = now;
    if (cfg_.scene_hz > 0 && now - scene_last_t_ >= 1.0 / cfg_.scene_hz) {
      scene_last_t_ = now;
      std::vector<float> keep;
      if (s.scan.empty()) keep.swap(scene_.scan);
      scene_ = s;
      if (!keep.empty()) scene_.scan.swap(keep);
      scene_key_ = key;
      auto it = infos_.find(key);
      scene_info_ = it != infos_.end() ? it->second : EpisodeInfo();
      ++scene_version_;
    }
  }
}

void MonitorState::OnEpisodeEnd(const EpisodeResult& r) {
  std::lock_guard<std::mutex> l(mu_);
  infos_.erase(r.key);
  if (!r.complete) {
    ++incomplete_;
    return;
  }
  ++outcomes_[OutcomeLabel(r.outcome)];
  rolling_.push_back(r.outcome);
  while (int(rolling_.size()) > std::max(1, cfg_.rolling_episodes)) rolling_.pop_front();
  if (r.disagreement == Disagreement::kLaserOnly) ++laser_only_;
  if (r.disagreement == Disagreement::kGeometryOnly) ++geometry_only_;
  const CollisionAttribution& ca = r.collision;
  if (ca.with == CollisionObject::kStatic) ++collisions_[{"static", ""}];
  if (ca.with == CollisionObject::kHuman) {
    const std::string& cls = r.CollisionClassName();
    ++collisions_[{cls.empty() ? "unknown" : cls, ca.pedestrian_driven() ? "pedestrian" : "robot"}];
  }
  for (size_t c = 0; c < r.classes.size() && c < r.class_names.size(); ++c) {
    const ClassEpisodeStats& cs = r.classes[c];
    if (!cs.present) continue;
    const std::string& n = r.class_names[c];
    if (!classes_.count(n)) class_order_.push_back(n);
    ClassSums& s = classes_[n];
    ++s.episodes;
    s.min_dist_sum += cs.min_dist_m;
    s.hs += r.ZoneSeconds(cs.human_steps_static);
    s.hd += r.ZoneSeconds(cs.human_steps_dynamic);
    s.as += r.ZoneSeconds(cs.any_steps_static);
    s.ad += r.ZoneSeconds(cs.any_steps_dynamic);
  }
}

void MonitorState::OnScan(const std::string& server, uint32_t env, const float* ranges, size_t n,
                          double first_beam_rad) {
  std::lock_guard<std::mutex> l(mu_);
  if (!has_focus_ || focus_.server != server || focus_.env != env) return;
  scene_.scan.assign(ranges, ranges + n);
  scene_.scan_first_beam_rad = first_beam_rad;
}

bool MonitorState::IsFocus(const std::string& server, uint32_t env) const {
  std::lock_guard<std::mutex> l(mu_);
  return has_focus_ && focus_.server == server && focus_.env == env;
}

void MonitorState::OnRejected(const std::string& server, const std::string& reason, int64_t n) {
  std::lock_guard<std::mutex> l(mu_);
  rejected_[{server, reason}] += n;
}

void MonitorState::SetOpenEpisodes(int64_t n) {
  std::lock_guard<std::mutex> l(mu_);
  open_ = n;
}

double MonitorState::StepsPerSecond(const ServerStats& s, double now) const {
  if (s.history.size() < 2) return 0.0;
  // Idle servers decay to 0: no snapshot within the window means no samples.
  if (now - s.history.back().first > cfg_.rate_window_s) return 0.0;
  const auto& a = s.history.front();
  const double dt = std::max(now, s.history.back().first) - a.first;
  return dt > 0 ? double(s.samples - a.second) / dt : 0.0;
}

std::string MonitorState::PrometheusText() const {
  const double now = cfg_.now();
  std::lock_guard<std::mutex> l(mu_);
  std::ostringstream o;
  int64_t complete = 0;
  for (const auto& kv : outcomes_) complete += kv.second;
  Head(o, "navsafe_eval_episodes_total", "counter",
       "Finished episodes seen by the evaluator, by outcome (incomplete: gaps or lost server).");
  for (const char* oc : {"success", "collision", "timeout", "error"}) {
    auto it = outcomes_.find(oc);
    o << "navsafe_eval_episodes_total{outcome=\"" << oc << "\"} "
      << (it == outcomes_.end() ? 0 : it->second) << "\n";
  }
  o << "navsafe_eval_episodes_total{outcome=\"incomplete\"} " << incomplete_ << "\n";
  auto rate = [&](const char* oc) {
    auto it = outcomes_.find(oc);
    return complete > 0 ? double(it == outcomes_.end() ? 0 : it->second) / double(complete)
                        : std::nan("");
  };
  Head(o, "navsafe_eval_success_rate", "gauge", "Success share of complete episodes.");
  o << "navsafe_eval_success_rate " << PNum(rate("success")) << "\n";
  Head(o, "navsafe_eval_collision_rate", "gauge",
       "Collision share (server's laser rule) of complete episodes.");
  o << "navsafe_eval_collision_rate " << PNum(rate("collision")) << "\n";
  Head(o, "navsafe_eval_timeout_rate", "gauge", "Timeout share of complete episodes.");
  o << "navsafe_eval_timeout_rate " << PNum(rate("timeout")) << "\n";
  int64_t rs = 0, rc = 0;
  for (Outcome x : rolling_) {
    rs += x == Outcome::kSuccess;
    rc += x == Outcome::kCollision;
  }
  const double rn = double(rolling_.size());
  Head(o, "navsafe_eval_rolling_success_rate", "gauge",
       "Success share of the last rolling_episodes complete episodes.");
  o << "navsafe_eval_rolling_success_rate " << PNum(rn > 0 ? rs / rn : std::nan("")) << "\n";
  Head(o, "navsafe_eval_rolling_collision_rate", "gauge",
       "Collision share of the last rolling_episodes complete episodes.");
  o << "navsafe_eval_rolling_collision_rate " << PNum(rn > 0 ? rc / rn : std::nan("")) << "\n";
  Head(o, "navsafe_eval_zone_time_seconds", "gauge",
       "Mean time per episode inside the class's safety zone [sim s]; convention human_steps "
       "(authors') or any_step (plain); zone static or dynamic.");
  for (const std::string& n : class_order_) {
    const ClassSums& s = classes_.at(n);
    const double e = double(std::max<int64_t>(1, s.episodes));
    const std::pair<const char*, double> rows[] = {{"human_steps\",zone=\"static", s.hs},
                                                   {"human_steps\",zone=\"dynamic", s.hd},
                                                   {"any_step\",zone=\"static", s.as},
                                                   {"any_step\",zone=\"dynamic", s.ad}};
    for (const auto& r : rows)
      o << "navsafe_eval_zone_time_seconds{class=\"" << Lbl(n) << "\",convention=\"" << r.first
        << "\"} " << PNum(r.second / e) << "\n";
  }
  Head(o, "navsafe_eval_min_distance_meters", "gauge",
       "Mean over episodes of the minimum robot-human centre distance, per class.");
  for (const std::string& n : class_order_) {
    const ClassSums& s = classes_.at(n);
    o << "navsafe_eval_min_distance_meters{class=\"" << Lbl(n) << "\"} "
      << PNum(s.episodes ? s.min_dist_sum / double(s.episodes) : std::nan("")) << "\n";
  }
  Head(o, "navsafe_eval_samples_total", "counter", "World-state samples accepted, per server.");
  for (const auto& kv : servers_)
    o << "navsafe_eval_samples_total{server=\"" << Lbl(kv.first) << "\"} " << kv.second.samples
      << "\n";
  Head(o, "navsafe_eval_steps_per_second", "gauge",
       "World-state samples per second per server over the last rate window.");
  for (const auto& kv : servers_)
    o << "navsafe_eval_steps_per_second{server=\"" << Lbl(kv.first) << "\"} "
      << PNum(StepsPerSecond(kv.second, now)) << "\n";
  Head(o, "navsafe_eval_rejected_samples_total", "counter",
       "Samples dropped (malformed, duplicate, unknown episode, ...), per server and reason.");
  for (const auto& kv : rejected_)
    o << "navsafe_eval_rejected_samples_total{server=\"" << Lbl(kv.first.first) << "\",reason=\""
      << Lbl(kv.first.second) << "\"} " << kv.second << "\n";
  Head(o, "navsafe_eval_contact_disagreements_total", "counter",
       "Episodes where the laser outcome and geometric contact disagree.");
  o << "navsafe_eval_contact_disagreements_total{kind=\"laser_only\"} " << laser_only_ << "\n";
  o << "navsafe_eval_contact_disagreements_total{kind=\"geometry_only\"} " << geometry_only_
    << "\n";
  Head(o, "navsafe_eval_collisions_total", "counter",
       "Collision episodes by what was hit (a class, or static) and who closed in.");
  for (const auto& kv : collisions_) {
    o << "navsafe_eval_collisions_total{with=\"" << Lbl(kv.first.first) << "\"";
    if (!kv.first.second.empty()) o << ",driver=\"" << kv.first.second << "\"";
    o << "} " << kv.second << "\n";
  }
  Head(o, "navsafe_eval_open_episodes", "gauge", "Episodes currently being tracked.");
  o << "navsafe_eval_open_episodes " << open_ << "\n";
  return o.str();
}

std::string MonitorState::MetricsJson() const {
  const double now = cfg_.now();
  std::lock_guard<std::mutex> l(mu_);
  int64_t complete = 0;
  for (const auto& kv : outcomes_) complete += kv.second;
  auto count = [&](const char* oc) {
    auto it = outcomes_.find(oc);
    return it == outcomes_.end() ? int64_t(0) : it->second;
  };
  Json o = Json::object();
  o["complete"] = complete;
  o["incomplete"] = incomplete_;
  o["success"] = count("success");
  o["collision"] = count("collision");
  o["timeout"] = count("timeout");
  o["open"] = open_;
  int64_t rs = 0, rc = 0, rt = 0;
  for (Outcome x : rolling_) {
    rs += x == Outcome::kSuccess;
    rc += x == Outcome::kCollision;
    rt += x == Outcome::kTimeout;
  }
  const double rn = double(rolling_.size());
  Json rolling = Json::object();
  rolling["n"] = rolling_.size();
  rolling["success"] = rn > 0 ? rs / rn : std::nan("");
  rolling["collision"] = rn > 0 ? rc / rn : std::nan("");
  rolling["timeout"] = rn > 0 ? rt / rn : std::nan("");
  o["rolling"] = std::move(rolling);
  Json servers = Json::array();
  for (const auto& kv : servers_) {
    Json s = Json::object();
    s["name"] = kv.first;
    s["samples"] = kv.second.samples;
    s["steps_per_s"] = StepsPerSecond(kv.second, now);
    servers.push_back(std::move(s));
  }
  o["servers"] = std::move(servers);
  int64_t rej = 0;
  for (const auto& kv : rejected_) rej += kv.second;
  o["rejected"] = rej;
  o["laser_only"] = laser_only_;
  o["geometry_only"] = geometry_only_;
  Json classes = Json::array();
  for (const std::string& n : class_order_) {
    const ClassSums& s = classes_.at(n);
    const double e = double(std::max<int64_t>(1, s.episodes));
    Json c = Json::object();
    c["name"] = n;
    c["episodes"] = s.episodes;
    c["min_dist"] = s.min_dist_sum / e;
    c["t_hs"] = s.hs / e;
    c["t_hd"] = s.hd / e;
    c["t_as"] = s.as / e;
    c["t_ad"] = s.ad / e;
    classes.push_back(std::move(c));
  }
  o["classes"] = std::move(classes);
  return Dump(o);
}

uint64_t MonitorState::scene_version() const {
  std::lock_guard<std::mutex> l(mu_);
  return scene_version_;
}

std::string MonitorState::SceneJson(uint64_t* version) const {
  std::lock_guard<std::mutex> l(mu_);
  if (version) *version = scene_version_;
  if (scene_version_ == 0) return "";
  const WorldSample& s = scene_;
  const EpisodeInfo& info = scene_info_;
  Json o = Json::object();
  o["server"] = scene_key_.server;
  o["env"] = scene_key_.env;
  o["episode"] = scene_key_.episode;
  o["step"] = s.step;
  o["t"] = s.step * info.dt_s;
  o["robot"] = {{"x", s.robot_pos.x},       {"y", s.robot_pos.y}, {"theta", s.robot_theta_rad},
                {"r", info.robot_radius_m}, {"v", s.robot_v_mps}, {"w", s.robot_w_radps}};
  o["goal"] = {{"x", info.goal.x}, {"y", info.goal.y}};
  o["classes"] = info.class_names;
  Json humans = Json::array();
  for (const HumanSample& h : s.humans) {
    Json j = Json::object();
    j["c"] = h.class_index;
    j["x"] = h.pos.x;
    j["y"] = h.pos.y;
    j["r"] = h.radius_m;
    j["s"] = h.in_static;
    j["d"] = h.in_dynamic;
    const size_t c = size_t(h.class_index);
    if (c < info.class_static_zone_m.size()) {
      // Zone geometry for drawing (SPEC §4).
      const double dsz = info.class_static_zone_m[c];
      const double v = h.vel.Norm();
      const double rad = v < 1e-9 ? dsz : info.zones.k_v * v + dsz;
      double open =
          v < 1e-9 ? 2 * kPi : (11.0 * kPi / 6.0) * std::exp(-1.4 * info.zones.a_v * v) + kPi / 6.0;
      if (!info.zones.sector) open = 2 * kPi;
      j["zs"] = dsz;
      j["zd"] = rad;
      j["zo"] = std::min(open, 2 * kPi);
      j["zh"] = std::atan2(h.vel.y, h.vel.x);
    }
    humans.push_back(std::move(j));
  }
  o["humans"] = std::move(humans);
  // Millimetres are enough for drawing and keep the 360 beams short.
  Json ranges = Json::array();
  for (float r : s.scan) {
    if (std::isfinite(r)) {
      ranges.push_back(std::round(double(r) * 1000.0) / 1000.0);
    } else {
      ranges.push_back(nullptr);
    }
  }
  o["scan"] = {{"first", s.scan_first_beam_rad}, {"ranges", std::move(ranges)}};
  Json walls = Json::array();
  const size_t nw = std::min<size_t>(info.walls.size(), 4000);
  for (size_t i = 0; i < nw; ++i) {
    const Segment& w = info.walls[i];
    walls.push_back({w.a.x, w.a.y, w.b.x, w.b.y});
  }
  o["walls"] = std::move(walls);
  return Dump(o);
}

// ---------------------------------------------------------------- Monitor

struct Monitor::Impl {
  httplib::Server server;
  std::thread thread;
  std::mutex mu;
  std::condition_variable cv;
  bool stopping = false;
  std::atomic<int> event_clients{0};
};

Monitor::Monitor(MonitorConfig cfg) : cfg_(cfg), state_(new MonitorState(cfg)), impl_(new Impl) {}

Monitor::~Monitor() { Stop(); }

std::string Monitor::url() const {
  return "http://" + cfg_.bind_address + ":" + std::to_string(port_) + "/";
}

Status Monitor::Start() {
  if (impl_->thread.joinable()) return Status::Ok();
  if (cfg_.port < 0 || cfg_.port > 65535)
    return Status::InvalidArgument("monitor: port must be in [0, 65535], got " +
                                   std::to_string(cfg_.port));
  Impl* impl = impl_.get();
  MonitorState* st = state_.get();
  // One thread per connection (httplib): the event streams, plus room for
  // scrapers and for slow or idle connections, which hold a thread until
  // their read times out (8-10 slow sockets used to starve /metrics with a
  // pool of max_event_clients + 4 and a 5 s read timeout).
  const int pool = std::max(1, cfg_.max_event_clients) + 60;
  impl->server.new_task_queue = [pool] { return new httplib::ThreadPool(size_t(pool)); };
  // SO_REUSEADDR only: httplib's default also sets SO_REUSEPORT, which would
  // let a second evaluator share (and silently split) the port.
  impl->server.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<void*>(&yes), sizeof(yes));
  });
  impl->server.set_keep_alive_max_count(100);
  impl->server.set_keep_alive_timeout(2);
  impl->server.set_read_timeout(2, 0);
  impl->server.set_write_timeout(5, 0);
  impl->server.Get("/metrics", [st](const httplib::Request&, httplib::Response& res) {
    res.set_content(st->PrometheusText(), "text/plain; version=0.0.4; charset=utf-8");
  });
  impl->server.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(LivePageHtml(), "text/html; charset=utf-8");
  });
  // The JSON the events carry, for clients that poll (the live page when
  // its event stream fails): never cached.
  impl->server.Get("/metrics.json", [st](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    res.set_content(st->MetricsJson(), "application/json");
  });
  impl->server.Get("/scene.json", [st](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    const std::string s = st->SceneJson(nullptr);
    res.set_content(s.empty() ? "{}" : s, "application/json");
  });
  const int max_clients = std::max(1, cfg_.max_event_clients);
  const double scene_period = cfg_.scene_hz > 0 ? 1.0 / cfg_.scene_hz : 1.0;
  impl->server.Get("/events", [impl, st, max_clients, scene_period](const httplib::Request&,
                                                                    httplib::Response& res) {
    if (impl->event_clients.fetch_add(1) >= max_clients) {
      impl->event_clients.fetch_sub(1);
      res.status = 503;
      res.set_content("too many event streams\n", "text/plain");
      return;
    }
    res.set_header("Cache-Control", "no-cache");
    auto last_scene = std::make_shared<uint64_t>(0);
    auto last_metrics = std::make_shared<double>(-1e30);
    res.set_chunked_content_provider(
        "text/event-stream",
        [impl, st, scene_period, last_scene, last_metrics](size_t, httplib::DataSink& sink) {
          {
            std::unique_lock<std::mutex> l(impl->mu);
            impl->cv.wait_for(l, std::chrono::duration<double>(scene_period),
                              [impl] { return impl->stopping; });
            if (impl->stopping) {
              sink.done();
              return true;
            }
          }
          std::string out;
          if (st->scene_version() != *last_scene) {
            const std::string scene = st->SceneJson(last_scene.get());
            if (!scene.empty()) out += "event: scene\ndata: " + scene + "\n\n";
          }
          const double now = st->Now();
          if (now - *last_metrics >= 1.0) {
            *last_metrics = now;
            out += "event: metrics\ndata: " + st->MetricsJson() + "\n\n";
          }
          if (out.empty()) out = ": keep-alive\n\n";
          return sink.write(out.data(), out.size());
        },
        [impl](bool) { impl->event_clients.fetch_sub(1); });
  });
  const int port = cfg_.port == 0
                       ? impl->server.bind_to_any_port(cfg_.bind_address)
                       : (impl->server.bind_to_port(cfg_.bind_address, cfg_.port) ? cfg_.port : -1);
  if (port <= 0)
    return Status::Unavailable("monitor: cannot bind " + cfg_.bind_address + ":" +
                               std::to_string(cfg_.port) +
                               (cfg_.port != 0 ? " (in use? --port 0 takes any free port)"
                                               : " (is --bind an address of this machine?)"));
  port_ = port;
  impl->thread = std::thread([impl] { impl->server.listen_after_bind(); });
  // Wait until the accept loop runs: httplib's stop() before that point is
  // lost and the loop would never end.
  for (int i = 0; i < 5000 && !impl->server.is_running(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (!impl->server.is_running()) {
    Stop();
    return Status::Internal("monitor: the HTTP server did not start on " + cfg_.bind_address + ":" +
                            std::to_string(port_));
  }
  return Status::Ok();
}

void Monitor::Stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  {
    std::lock_guard<std::mutex> l(impl_->mu);
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  impl_->server.stop();
  impl_->thread.join();
}

}  // namespace eval
}  // namespace navsafe
