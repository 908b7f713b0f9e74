// navsafe-ros2-bridge: a real-time navsafe-server's robots as ROS 2 topics
// (docs/ros2.md). Usage: navsafe-ros2-bridge [--server-id ID] [--domain N]
// [--ros-domain N] ...; see --help. Exit codes: 0 after SIGINT/SIGTERM,
// 1 bad command line or environment, 3 start-up failure (no server, a
// lockstep server), 4 the server was lost.
#include <signal.h>

#include <atomic>
#include <cstdlib>
#include <ctime>
#include <mutex>
#include <string>
#include <thread>

#include <spdlog/spdlog.h>

#include "navsafe/common/cli.h"
#include "navsafe/common/cli_app.h"
#include "navsafe/ros2/bridge.h"

namespace {

struct Args {
  std::string server_id;
  int domain_id = -1;
  std::string partition;
  std::string transport;
  int ros_domain_id = -1;
  std::string robot_prefix = "robot_";
  bool no_clock = false;
  bool own = false;
  double server_timeout_s = 30.0;
  std::string log_level = "info";
};

int ParseArgs(int argc, char** argv, Args* a) {
  namespace cli = navsafe::cli;
  CLI::App app(
      "Publishes a real-time navsafe-server's robots as ROS 2 topics (rt/robot_<k>/scan, odom, "
      "people, rt/tf, rt/clock) and drives them from rt/robot_<k>/cmd_vel (docs/ros2.md).",
      "navsafe-ros2-bridge");
  cli::Configure(&app);
  cli::AddString(&app, "--server-id", &a->server_id,
                 "The server to bridge (default: the first live real-time server)", "ID");
  cli::AddInt(&app, "--domain", &a->domain_id, 0, 232, "navsafe's DDS domain id")->default_str("");
  cli::AddString(&app, "--partition", &a->partition, "navsafe's DDS partition", "P");
  cli::AddChoice(&app, "--transport", &a->transport, {"shm_udp", "udp", "loopback", "discovery"},
                 "DDS transports (both sides)");
  cli::AddInt(&app, "--ros-domain", &a->ros_domain_id, 0, 232,
              "The ROS 2 side's domain (default: ROS_DOMAIN_ID, else navsafe's domain)")
      ->default_str("");
  cli::AddString(&app, "--robot-prefix", &a->robot_prefix,
                 "Robot k is <prefix><k> (topics and frames)", "NAME");
  app.add_flag("--no-clock", a->no_clock, "Do not publish rt/clock");
  app.add_flag("--own", a->own,
               "RESET the envs to take exclusive control (default: follow the running episodes)");
  cli::AddDouble(&app, "--server-timeout", &a->server_timeout_s, 0.1, 3600.0,
                 "Seconds to wait for the server at start");
  cli::AddChoice(&app, "--log-level", &a->log_level, {"debug", "info", "warn"}, "Log level");
  app.footer(
      "Command-line values override NAVSAFE_* environment variables. Exit codes: 0 after "
      "SIGINT/SIGTERM, 1 bad command line, 3 start-up failure, 4 server lost.");
  return cli::Parse(&app, argc, argv, 1);
}

std::mutex g_mu;
navsafe::ros2::Bridge* g_bridge = nullptr;
std::atomic<bool> g_stop{false};
std::atomic<bool> g_done{false};

void SignalThread() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  const timespec period{0, 100000000};
  while (!g_done.load()) {
    const int sig = sigtimedwait(&set, nullptr, &period);
    if (sig != SIGINT && sig != SIGTERM) continue;
    g_stop = true;
    std::lock_guard<std::mutex> lock(g_mu);
    if (g_bridge != nullptr) g_bridge->Stop();
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace navsafe;
  Args args;
  if (const int rc = ParseArgs(argc, argv, &args); rc >= 0) return rc;
  spdlog::set_level(spdlog::level::from_str(args.log_level));
  spdlog::set_pattern("[%H:%M:%S.%e] [navsafe-ros2-bridge] [%l] %v");

  ros2::BridgeOptions opt;
  Status st = navsafe::dds::ApplyEnvironment(&opt.dds);
  if (st.ok() && args.domain_id >= 0) opt.dds.domain_id = args.domain_id;
  if (st.ok() && !args.partition.empty()) opt.dds.partition = args.partition;
  if (st.ok() && !args.transport.empty())
    st = navsafe::dds::ParseTransport(args.transport, &opt.dds.transport);
  if (st.ok()) st = navsafe::dds::ValidateDdsOptions(opt.dds);
  opt.ros_domain_id = args.ros_domain_id;
  if (st.ok() && opt.ros_domain_id < 0) {
    if (const char* e = std::getenv("ROS_DOMAIN_ID"); e != nullptr && *e != '\0') {
      long long v = 0;
      std::string err;
      if (!navsafe::ParseIntArg("ROS_DOMAIN_ID", e, 0, 232, &v, &err)) {
        st = Status::InvalidArgument(err);
      } else {
        opt.ros_domain_id = int(v);
      }
    }
  }
  opt.server_id = args.server_id;
  opt.robot_prefix = args.robot_prefix;
  opt.publish_clock = !args.no_clock;
  opt.own = args.own;
  opt.server_timeout_s = args.server_timeout_s;
  if (st.ok()) st = ros2::ValidateRobotPrefix(opt.robot_prefix);
  if (!st.ok()) {
    spdlog::error("{}", st.ToString());
    return 1;
  }

  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread signals(SignalThread);

  int rc = 0;
  {
    std::unique_ptr<ros2::Bridge> bridge;
    st = ros2::Bridge::Create(opt, &bridge);
    if (!st.ok()) {
      spdlog::error("cannot start: {}", st.ToString());
      rc = 3;
    } else {
      {
        std::lock_guard<std::mutex> lock(g_mu);
        g_bridge = bridge.get();
        if (g_stop) bridge->Stop();
      }
      st = bridge->Run();
      {
        std::lock_guard<std::mutex> lock(g_mu);
        g_bridge = nullptr;
      }
      const ros2::BridgeStats s = bridge->stats();
      spdlog::info(
          "published scans={} odoms={} people={} clocks={}; twists={} forwarded={} dropped={} "
          "nonfinite={} out_of_box={} other_axes={}; world_foreign={} writes_failed={} "
          "samples_malformed={}",
          s.scans, s.odoms, s.people, s.clocks, s.twists, s.twists_forwarded, s.twists_dropped,
          s.twists_nonfinite, s.twists_out_of_box, s.twists_other_axes, s.world_foreign,
          s.writes_failed, s.twists_malformed);
      if (!st.ok()) {
        spdlog::error("{}", st.ToString());
        rc = 4;
      }
    }
  }
  g_done = true;
  signals.join();
  return rc;
}
