// navsafe-server: hosts K environments behind the DDS topics of
// docs/protocol.md. Usage: navsafe-server --config FILE [overrides]; see
// --help. Exit codes: 0 after SIGINT/SIGTERM (episodes ended, events
// published), 1 bad config or command line, 2 server id already in use,
// 3 other start-up failure.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "navsafe/common/child_process.h"
#include "navsafe/common/cli_app.h"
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

// The command line into `a`; -1 to go on, else the exit code (1 for a bad
// command line, as documented above).
int ParseArgs(int argc, char** argv, Args* a) {
  namespace cli = navsafe::cli;
  CLI::App app("Hosts K environments behind navsafe's DDS topics (docs/protocol.md).",
               "navsafe-server");
  cli::Configure(&app);
  cli::AddString(&app, "--config", &a->config, "Server config (ServerConfig .pbtxt)", "FILE")
      ->required();
  cli::AddString(&app, "--server-id", &a->server_id, "This server's id (default: the config's)",
                 "ID");
  cli::AddInt(&app, "--domain", &a->domain_id, 0, 232, "DDS domain id")->default_str("");
  cli::AddString(&app, "--partition", &a->partition, "DDS partition", "P");
  cli::AddChoice(&app, "--transport", &a->transport, {"shm_udp", "udp", "loopback", "discovery"},
                 "DDS transports");
  cli::AddInt(&app, "--num-envs", &a->num_envs, 0, 100000, "Environments hosted (K)")
      ->default_str("");
  cli::AddChoice(&app, "--mode", &a->mode, {"lockstep", "realtime"}, "Stepping mode");
  cli::AddString(&app, "--env-config", &a->env_config,
                 "Replaces the file's env_config (e.g. a policy's <policy>.env_config.pbtxt, so "
                 "the server observes as the policy was trained)",
                 "ENV.pbtxt");
  cli::AddChoice(&app, "--log-level", &a->log_level, {"debug", "info", "warn"}, "Log level");
  app.footer(
      "Command-line values override NAVSAFE_* environment variables, which override the config "
      "file. Exit codes: 0 after SIGINT/SIGTERM, 1 bad config or command line, 2 server id "
      "already in use, 3 other start-up failure.");
  return cli::Parse(&app, argc, argv, 1);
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

// The ROS 2 bridge of config block ros2_bridge (docs/ros2.md) as a child
// process for server `id`: navsafe-ros2-bridge beside this program (the
// installed layout), in the build tree's server/ros2/, or on PATH. Its output
// goes to this process's.
navsafe::Status StartRos2Bridge(const navsafe::server::ResolvedServerConfig& cfg,
                                const std::string& id, navsafe::server::ChildProcess* child) {
  const auto& b = cfg.cfg.ros2_bridge();
  std::string exe = b.executable();
  if (exe.empty()) {
    char buf[4096];
    const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
    const std::string self = n > 0 ? std::string(buf, size_t(n)) : std::string("./x");
    const std::string dir = self.substr(0, self.find_last_of('/'));
    exe = "navsafe-ros2-bridge";
    for (const std::string& p : {dir + "/navsafe-ros2-bridge", dir + "/ros2/navsafe-ros2-bridge"}) {
      if (::access(p.c_str(), X_OK) == 0) {
        exe = p;
        break;
      }
    }
  }
  std::vector<std::string> argv = {exe,
                                   "--server-id",
                                   id,
                                   "--domain",
                                   std::to_string(cfg.dds.domain_id),
                                   "--partition",
                                   cfg.dds.partition,
                                   "--transport",
                                   navsafe::dds::TransportName(cfg.dds.transport),
                                   "--robot-prefix",
                                   b.robot_prefix()};
  if (b.domain_id() >= 0) {
    argv.push_back("--ros-domain");
    argv.push_back(std::to_string(b.domain_id()));
  }
  if (!b.clock()) argv.push_back("--no-clock");
  if (b.own()) argv.push_back("--own");
  std::map<std::string, std::string> env = {{"NAVSAFE_DISCOVERY_SERVER", cfg.dds.discovery_server}};
  if (!cfg.dds.qos_file.empty()) env["NAVSAFE_QOS_FILE"] = cfg.dds.qos_file;
  spdlog::info("starting the ROS 2 bridge: {}", exe);
  return child->Start(argv, env, "");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace navsafe;
  Args args;
  if (const int rc = ParseArgs(argc, argv, &args); rc >= 0) return rc;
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
        // The ROS 2 bridge runs beside the server, from this (main) thread:
        // the child dies with it.
        server::ChildProcess bridge;
        if (cfg.cfg.ros2_bridge().enabled()) {
          st = StartRos2Bridge(cfg, srv->server_id(), &bridge);
          if (!st.ok()) spdlog::error("ROS 2 bridge: {}", st.ToString());
        }
        if (st.ok()) st = srv->Run();
        if (bridge.pid() > 0) {
          const int code = bridge.Stop(5.0);
          if (code != 0) spdlog::warn("the ROS 2 bridge exited with code {}", code);
        }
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
