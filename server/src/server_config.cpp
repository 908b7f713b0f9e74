#include "navsafe/server/server_config.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>

#include "navsafe/common/file_io.h"
#include "navsafe/common/scenario.h"

namespace navsafe {
namespace server {
namespace {

class FirstError : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (first.empty()) {
      first =
          "line " + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " + message;
    }
  }
  std::string first;
};

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string Join(const std::string& dir, const std::string& p) {
  if (p.empty() || p[0] == '/') return p;
  return dir + "/" + p;
}

Status Field(const std::string& name, const std::string& value, const std::string& why) {
  return Status::InvalidArgument("server config: " + name + " = " + value + " " + why);
}

std::string Num(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

}  // namespace

std::string DirName(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

Status LoadServerConfig(const std::string& path, server_config::ServerConfig* out) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "server config file", kMaxTextFileBytes, &text));
  server_config::ServerConfig cfg;
  if (EndsWith(path, ".json")) {
    google::protobuf::util::JsonParseOptions opt;
    opt.ignore_unknown_fields = false;
    auto st = google::protobuf::util::JsonStringToMessage(text, &cfg, opt);
    if (!st.ok()) return Status::InvalidArgument(path + ": JSON: " + std::string(st.message()));
  } else {
    google::protobuf::TextFormat::Parser parser;
    FirstError errors;
    parser.RecordErrorsTo(&errors);
    if (!parser.ParseFromString(text, &cfg)) {
      return Status::InvalidArgument(path + ": " + errors.first);
    }
  }
  *out = std::move(cfg);
  return Status::Ok();
}

Status ResolveServerConfig(const server_config::ServerConfig& cfg_in, const std::string& config_dir,
                           ResolvedServerConfig* out) {
  ResolvedServerConfig r;
  r.cfg = cfg_in;
  const auto& c = r.cfg;
  if (c.num_envs() < 1 || c.num_envs() > 64) {
    return Field("num_envs", std::to_string(c.num_envs()), "is out of [1, 64]");
  }
  if (c.threads() < 1 || c.threads() > 64) {
    return Field("threads", std::to_string(c.threads()), "is out of [1, 64]");
  }
  if (c.num_humans() < -1 || c.num_humans() > 64) {
    return Field("num_humans", std::to_string(c.num_humans()), "is out of [-1, 64]");
  }
  auto nonneg = [](const char* name, double v) -> Status {
    if (!std::isfinite(v) || v < 0.0) return Field(name, Num(v), "must be finite and >= 0");
    return Status::Ok();
  };
  NAVSAFE_RETURN_IF_ERROR(nonneg("action_timeout_s", c.action_timeout_s()));
  NAVSAFE_RETURN_IF_ERROR(nonneg("realtime_rate_hz", c.realtime_rate_hz()));
  NAVSAFE_RETURN_IF_ERROR(nonneg("command_timeout_s", c.command_timeout_s()));
  NAVSAFE_RETURN_IF_ERROR(nonneg("id_check_s", c.id_check_s()));
  NAVSAFE_RETURN_IF_ERROR(nonneg("match_wait_s", c.match_wait_s()));
  if (!std::isfinite(c.status_period_s()) || c.status_period_s() < 0.05) {
    return Field("status_period_s", Num(c.status_period_s()), "must be >= 0.05");
  }
  // Upper bounds: seconds become int64 nanoseconds (a timeout of 1e12 s
  // overflowed and aborted every episode at step 0).
  auto at_most = [](const char* name, double v, double max) -> Status {
    if (v > max) return Field(name, Num(v), "is above " + Num(max));
    return Status::Ok();
  };
  NAVSAFE_RETURN_IF_ERROR(at_most("action_timeout_s", c.action_timeout_s(), 86400.0));
  NAVSAFE_RETURN_IF_ERROR(at_most("command_timeout_s", c.command_timeout_s(), 3600.0));
  NAVSAFE_RETURN_IF_ERROR(at_most("id_check_s", c.id_check_s(), 600.0));
  NAVSAFE_RETURN_IF_ERROR(at_most("match_wait_s", c.match_wait_s(), 3600.0));
  NAVSAFE_RETURN_IF_ERROR(at_most("status_period_s", c.status_period_s(), 3600.0));
  if (c.realtime_rate_hz() > 0.0 && c.realtime_rate_hz() < 0.01) {
    return Field("realtime_rate_hz", Num(c.realtime_rate_hz()), "is below 0.01 (0 = 1/dt)");
  }
  if (c.reply_table_size() < 1 || c.reply_table_size() > 2048) {
    return Field("reply_table_size", std::to_string(c.reply_table_size()), "is out of [1, 2048]");
  }
  if (!std::isfinite(c.client_quiet_s()) || c.client_quiet_s() < 1.0 ||
      c.client_quiet_s() > 86400.0) {
    return Field("client_quiet_s", Num(c.client_quiet_s()), "is out of [1, 86400]");
  }
  if (!std::isfinite(c.client_lost_grace_s()) || c.client_lost_grace_s() < 0.0 ||
      c.client_lost_grace_s() > 60.0) {
    return Field("client_lost_grace_s", Num(c.client_lost_grace_s()), "is out of [0, 60]");
  }
  if (c.realtime_rate_hz() > 10000.0) {
    return Field("realtime_rate_hz", Num(c.realtime_rate_hz()), "is above 10000");
  }
  if (c.world_state_every() < 0) {
    return Field("world_state_every", std::to_string(c.world_state_every()), "must be >= 0");
  }
  if (c.world_batch_rows() < 1 || c.world_batch_rows() > 1024) {
    return Field("world_batch_rows", std::to_string(c.world_batch_rows()), "must be in [1, 1024]");
  }
  if (!std::isfinite(c.world_batch_max_age_s()) || c.world_batch_max_age_s() < 0 ||
      c.world_batch_max_age_s() > 1.0) {
    return Field("world_batch_max_age_s", Num(c.world_batch_max_age_s()),
                 "must be in [0, 1] (the evaluator waits 2 s for an episode's last states)");
  }
  if (c.shm_ring_slots() < 2 || c.shm_ring_slots() > 1024) {
    return Field("shm_ring_slots", std::to_string(c.shm_ring_slots()), "is out of [2, 1024]");
  }
  if (c.shm_poll_us() < 0 || c.shm_poll_us() > 100000) {
    return Field("shm_poll_us", std::to_string(c.shm_poll_us()), "is out of [0, 100000]");
  }
  if (c.benchmark_hard() && c.benchmark_crossing()) {
    return Field("benchmark_crossing", "true", "does not go with benchmark_hard (one set)");
  }
  if (!c.benchmark_set().empty()) {
    BenchmarkSet named;
    if (!BenchmarkSetByName(c.benchmark_set(), &named)) {
      return Field("benchmark_set", "\"" + c.benchmark_set() + "\"",
                   "must be one of " + BenchmarkSetNames());
    }
    if (c.benchmark_hard() || c.benchmark_crossing()) {
      return Field("benchmark_set", "\"" + c.benchmark_set() + "\"",
                   "does not go with benchmark_hard or benchmark_crossing (one set)");
    }
  }
  if (c.ros2_bridge().enabled()) {
    const auto& b = c.ros2_bridge();
    if (c.mode() != server_config::MODE_REALTIME) {
      return Field("ros2_bridge.enabled", "true", "needs mode: MODE_REALTIME");
    }
    if (b.domain_id() < -1 || b.domain_id() > 232) {
      return Field("ros2_bridge.domain_id", std::to_string(b.domain_id()), "is out of [-1, 232]");
    }
    const std::string& p = b.robot_prefix();
    bool ok = !p.empty() && p.size() <= 32 &&
              (std::isalpha(static_cast<unsigned char>(p[0])) || p[0] == '_');
    for (char ch : p) ok = ok && (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_');
    if (!ok) {
      return Field("ros2_bridge.robot_prefix", "\"" + p + "\"",
                   "is not a ROS 2 name token ([A-Za-z_][A-Za-z0-9_]*, at most 32 characters)");
    }
  }
  if (c.env_config().empty()) return Field("env_config", "\"\"", "must name an EnvConfig file");
  r.env_config_path = Join(config_dir, c.env_config());
  r.scenario_dir = Join(config_dir, c.scenario_dir());

  // DDS: file, then the environment.
  const auto& d = c.dds();
  r.dds.domain_id = d.domain_id();
  r.dds.partition = d.partition();
  r.dds.qos_file = d.qos_file().empty() ? std::string() : Join(config_dir, d.qos_file());
  switch (d.transport()) {
    case server_config::TRANSPORT_SHM_UDP:
      r.dds.transport = dds::Transport::kShmUdp;
      break;
    case server_config::TRANSPORT_UDP:
      r.dds.transport = dds::Transport::kUdp;
      break;
    case server_config::TRANSPORT_LOOPBACK:
      r.dds.transport = dds::Transport::kLoopback;
      break;
    case server_config::TRANSPORT_DISCOVERY:
      r.dds.transport = dds::Transport::kDiscovery;
      break;
  }
  r.dds.discovery_server = d.discovery_server();
  r.dds.participant_name = "navsafe-server";
  Status st = dds::ApplyEnvironment(&r.dds);
  if (!st.ok()) return Status::InvalidArgument("server config: " + st.message());

  // Server id: NAVSAFE_SERVER_ID, then the file, else derived.
  std::string id = c.server_id();
  if (const char* v = std::getenv("NAVSAFE_SERVER_ID"); v != nullptr && *v != '\0') id = v;
  if (id.empty()) {
    r.server_id = dds::DeriveServerId();
    r.explicit_id = false;
  } else {
    st = dds::ValidateServerId(id);
    if (!st.ok()) return Status::InvalidArgument("server config: server_id: " + st.message());
    r.server_id = id;
    r.explicit_id = true;
  }
  *out = std::move(r);
  return Status::Ok();
}

}  // namespace server
}  // namespace navsafe
