// navsafe-server: hosts K environments behind the DDS topics of
// docs/protocol.md. Usage: navsafe-server --config FILE [overrides]; see
// --help. Exit codes: 0 after SIGINT/SIGTERM (episodes ended, events
// published), 1 bad config or command line, 2 server id already in use,
// 3 other start-up failure.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <mutex>
#include <string>
#include <thread>

#include <spdlog/spdlog.h>

#include "navsafe/server/server_config.h"
#include "navsafe/server/sim_server.h"

namespace {

struct Args {
  std::string config;
  std::string server_id;
  int domain_id = -1;
  std::string partition;
  std::string transport;
  int num_envs = -1;
  std::string mode;
  std::string env_config;
  std::string log_level = "info";
};

void Usage(FILE* out = stdout) {
  std::fprintf(out,
               "usage: navsafe-server --config FILE [--server-id ID] [--domain N] [--partition P]\n"
               "                      [--transport shm_udp|udp|loopback|discovery] [--num-envs K]\n"
               "                      [--mode lockstep|realtime] [--env-config ENV.pbtxt]\n"
               "                      [--log-level debug|info|warn]\n"
               "Command-line values override NAVSAFE_* environment variables, which override\n"
               "the config file. --env-config replaces the file's env_config (e.g. a policy's\n"
               "<policy>.env_config.pbtxt, so the server observes as the policy was trained).\n");
}

bool ParseArgs(int argc, char** argv, Args* a, std::string* err) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) {
        *err = k + " needs a value";
        return false;
      }
      *out = argv[++i];
      return true;
    };
    auto int_value = [&](int* out) {
      std::string v;
      if (!value(&v)) return false;
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || n < 0 || n > 100000) {
        *err = k + " " + v + " is not a non-negative integer";
        return false;
      }
      *out = int(n);
      return true;
    };
    bool ok = true;
    if (k == "--config")
      ok = value(&a->config);
    else if (k == "--server-id")
      ok = value(&a->server_id);
    else if (k == "--domain")
      ok = int_value(&a->domain_id);
    else if (k == "--partition")
      ok = value(&a->partition);
    else if (k == "--transport")
      ok = value(&a->transport);
    else if (k == "--num-envs")
      ok = int_value(&a->num_envs);
    else if (k == "--mode")
      ok = value(&a->mode);
    else if (k == "--env-config")
      ok = value(&a->env_config);
    else if (k == "--log-level")
      ok = value(&a->log_level);
    else if (k == "--help" || k == "-h") {
      Usage();
      std::exit(0);
    } else {
      *err = "unknown argument '" + k + "'";
      return false;
    }
    if (!ok) return false;
  }
  if (a->config.empty()) {
    *err = "--config is required";
    return false;
  }
  return true;
}

std::mutex g_mu;
navsafe::server::SimServer* g_server = nullptr;
std::atomic<bool> g_stop{false};
std::atomic<bool> g_done{false};

// Waits for SIGINT/SIGTERM (blocked in every thread) and stops the server.
void SignalThread() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  const timespec period{0, 100000000};
  while (!g_done.load()) {
    const int sig = sigtimedwait(&set, nullptr, &period);
    if (sig != SIGINT && sig != SIGTERM) continue;
    spdlog::info("signal {}: stopping", sig);
    g_stop = true;
    std::lock_guard<std::mutex> lock(g_mu);
    if (g_server != nullptr) g_server->Stop();
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace navsafe;
  Args args;
  std::string err;
  if (!ParseArgs(argc, argv, &args, &err)) {
    std::fprintf(stderr, "navsafe-server: %s\n", err.c_str());
    Usage(stderr);
    return 1;
  }
  spdlog::set_level(spdlog::level::from_str(args.log_level));
  spdlog::set_pattern("[%H:%M:%S.%e] [navsafe-server] [%l] %v");

  // Block the stop signals before any thread exists (DDS creates many).
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread signals(SignalThread);

  int rc = 0;
  {
    server_config::ServerConfig file;
    server::ResolvedServerConfig cfg;
    Status st = server::LoadServerConfig(args.config, &file);
    if (st.ok()) {
      if (args.num_envs >= 0) file.set_num_envs(args.num_envs);
      if (args.mode == "lockstep")
        file.set_mode(server_config::MODE_LOCKSTEP);
      else if (args.mode == "realtime")
        file.set_mode(server_config::MODE_REALTIME);
      else if (!args.mode.empty())
        st = Status::InvalidArgument("--mode '" + args.mode + "' is not lockstep or realtime");
    }
    if (st.ok()) st = server::ResolveServerConfig(file, server::DirName(args.config), &cfg);
    // The env of a policy's checkpoint (<policy>.env_config.pbtxt): the
    // observation it was trained on (e.g. dz's dynamic zone radii).
    if (st.ok() && !args.env_config.empty()) cfg.env_config_path = args.env_config;
    if (st.ok() && !args.server_id.empty()) {
      st = navsafe::dds::ValidateServerId(args.server_id);
      cfg.server_id = args.server_id;
      cfg.explicit_id = true;
    }
    if (st.ok() && args.domain_id >= 0) cfg.dds.domain_id = args.domain_id;
    if (st.ok() && !args.partition.empty()) cfg.dds.partition = args.partition;
    if (st.ok() && !args.transport.empty())
      st = navsafe::dds::ParseTransport(args.transport, &cfg.dds.transport);
    if (st.ok()) st = navsafe::dds::ValidateDdsOptions(cfg.dds);
    if (!st.ok()) {
      spdlog::error("{}", st.ToString());
      rc = 1;
    } else {
      std::unique_ptr<server::SimServer> srv;
      st = server::SimServer::Create(cfg, &srv);
      if (!st.ok()) {
        spdlog::error("cannot start: {}", st.ToString());
        rc = st.code() == Status::kUnavailable ? 2 : 3;
      } else {
        {
          std::lock_guard<std::mutex> lock(g_mu);
          g_server = srv.get();
          if (g_stop) srv->Stop();
        }
        st = srv->Run();
        {
          std::lock_guard<std::mutex> lock(g_mu);
          g_server = nullptr;
        }
        if (!st.ok()) {
          spdlog::error("{}", st.ToString());
          rc = 3;
        }
      }
    }
  }
  g_done = true;
  signals.join();
  return rc;
}
