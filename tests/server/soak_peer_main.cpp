// navsafe_test_soak_peer: the two DDS parts of scripts/soak.sh.
//
//   navsafe_test_soak_peer watch DOMAIN PARTITION PERIOD_S SECONDS
//     Prints one line per live server every PERIOD_S seconds, from its
//     ServerStatus heartbeat:
//       watch <unix_s> <server_id> <steps> <episodes> <reply_instances>
//             <controls_received> <controls_rejected> <clients_lost>
//             <writes_failed> <actions_foreign> <action_timeouts>
//   navsafe_test_soak_peer flood DOMAIN PARTITION RATE_HZ SECONDS
//     A foreign participant that sends RATE_HZ controls a second to every
//     server of the partition, each under a client id never used before,
//     none of which may change anything: PAUSE and SET_STAGE of env 0 (owned
//     by a planner: refused) and PAUSE of an env id out of range. Every one
//     is answered, so each costs the server a reply instance and a
//     duplicate-table entry (finding 1 of issue 28). Prints, at the end,
//       flood sent <n> replies <m> accepted <k>
//     It starts once two servers are up and env 0 of each has an owner,
//     and exits 1 if a control was accepted (the server let a stranger
//     change an owned env) or no reply came at all.
//
// Both run over the loopback transport, like the tests.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "raw_peer.h"
#include "test_support.h"

namespace navsafe {
namespace {

namespace fdds = eprosima::fastdds::dds;
using testing::RawPeer;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
using testing::TestDds;

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::unique_ptr<client::Client> Watcher(const TestDds& t) {
  client::ClientOptions o = testing::ClientOpts(t, "soak-watch");
  std::unique_ptr<client::Client> c;
  Status st = client::Client::Create(o, &c);
  if (!st.ok()) {
    std::fprintf(stderr, "soak peer: %s\n", st.ToString().c_str());
    return nullptr;
  }
  return c;
}

int Watch(const TestDds& t, double period_s, double seconds) {
  auto c = Watcher(t);
  if (!c) return 1;
  const double end = Now() + seconds;
  while (Now() < end && !g_stop) {
    for (const client::ServerInfo& si : c->Servers()) {
      const msg::ServerCounters& k = si.status.counters();
      const unsigned long long v[] = {k.steps(),
                                      k.episodes(),
                                      k.reply_instances(),
                                      k.controls_received(),
                                      k.controls_rejected(),
                                      k.clients_lost(),
                                      k.writes_failed(),
                                      k.actions_foreign(),
                                      k.action_timeouts()};
      std::printf("watch %.1f %s", Now(), si.server_id.c_str());
      for (unsigned long long x : v) std::printf(" %llu", x);
      std::printf("\n");
    }
    std::fflush(stdout);
    std::this_thread::sleep_for(std::chrono::milliseconds(int64_t(period_s * 1000)));
  }
  return 0;
}

int Flood(const TestDds& t, double rate_hz, double seconds) {
  auto c = Watcher(t);
  if (!c) return 1;
  if (!c->WaitForServers(1, 30.0).ok()) {
    std::fprintf(stderr, "soak peer: no server in 30 s\n");
    return 1;
  }
  // Until every server's env 0 has an owner (its planner's first RESET):
  // before that, a stranger's PAUSE of it is rightly accepted.
  const bool owned = testing::Eventually(60.0, [&] {
    auto v = c->Servers();
    if (v.size() < 2) return false;
    for (const client::ServerInfo& si : v) {
      if (si.status.envs().empty() || si.status.envs()[0].owner().size() == 0) return false;
    }
    return true;
  });
  if (!owned) {
    std::fprintf(stderr, "soak peer: env 0 of the servers got no owner in 60 s\n");
    return 1;
  }
  std::vector<std::unique_ptr<RawPeer>> peers;
  for (const client::ServerInfo& si : c->Servers()) {
    auto p = std::make_unique<RawPeer>();
    Status st = p->Init(t, si.status);
    if (!st.ok()) {
      std::fprintf(stderr, "soak peer: %s: %s\n", si.server_id.c_str(), st.ToString().c_str());
      return 1;
    }
    peers.push_back(std::move(p));
  }
  c.reset();
  std::printf("flood joined %zu server(s)\n", peers.size());
  std::fflush(stdout);
  uint64_t sent = 0, replies = 0, accepted = 0;
  const auto period = std::chrono::nanoseconds(int64_t(1e9 / rate_hz));
  auto next = std::chrono::steady_clock::now();
  const double end = Now() + seconds;
  while (Now() < end && !g_stop) {
    for (auto& p : peers) {
      msg::Control ctl;
      switch (sent % 3) {
        case 0:
          ctl.command(msg::CONTROL_PAUSE);
          ctl.env_ids({0});
          break;
        case 1:
          ctl.command(msg::CONTROL_SET_STAGE);
          ctl.stage(15);
          ctl.env_ids({0});
          break;
        default:
          ctl.command(msg::CONTROL_PAUSE);
          ctl.env_ids({999});
          break;
      }
      ctl.server_id(p->server);
      ctl.client_id("flood-" + std::to_string(sent));
      ctl.request_id(1);
      p->ctrl_w->write(&ctl);
      ++sent;
      fdds::SampleInfo info;
      msg::ControlReply r;
      while (p->reply_r->take_next_sample(&r, &info) ==
             eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        const std::string cid = r.client_id().c_str();
        if (cid.rfind("flood-", 0) != 0) continue;
        ++replies;
        if (r.ok()) ++accepted;
      }
    }
    next += period;
    std::this_thread::sleep_until(next);
  }
  std::printf("flood sent %llu replies %llu accepted %llu\n", (unsigned long long)sent,
              (unsigned long long)replies, (unsigned long long)accepted);
  return (accepted == 0 && replies > 0) ? 0 : 1;
}

}  // namespace
}  // namespace navsafe

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr,
                 "usage: %s watch DOMAIN PARTITION PERIOD_S SECONDS\n"
                 "       %s flood DOMAIN PARTITION RATE_HZ SECONDS\n",
                 argv[0], argv[0]);
    return 2;
  }
  signal(SIGINT, navsafe::OnSignal);
  signal(SIGTERM, navsafe::OnSignal);
  const std::string mode = argv[1];
  navsafe::testing::TestDds t;
  t.domain = std::atoi(argv[2]);
  t.partition = argv[3];
  const double x = std::atof(argv[4]);
  const double seconds = std::atof(argv[5]);
  if (!(x > 0) || !(seconds > 0)) {
    std::fprintf(stderr, "soak peer: PERIOD_S / RATE_HZ and SECONDS must be > 0\n");
    return 2;
  }
  if (mode == "watch") return navsafe::Watch(t, x, seconds);
  if (mode == "flood") return navsafe::Flood(t, x, seconds);
  std::fprintf(stderr, "soak peer: unknown mode '%s'\n", mode.c_str());
  return 2;
}
