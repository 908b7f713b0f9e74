// navsafe-server against a hostile or careless domain (issue 28), with real
// processes on loopback: more client ids than the reply writer has
// instances, client ids reused by other participants (a restart, a peer
// with a huge request id), SET_STAGE and takeover without ownership, a
// participant with a spoofed GUID prefix that leaves, and a flood of
// foreign actions against a lockstep client.
#include <atomic>
#include <cstdio>
#include <thread>

#include "navsafe/msg/protocolPubSubTypes.h"
#include "raw_peer.h"
#include "test_support.h"

namespace navsafe {
namespace {

using testing::ClientOpts;
using testing::Eventually;
using testing::MakeTestDds;
using testing::RawPeer;
using testing::StartServer;
using testing::TestDds;
using testing::WriteServerConfig;

std::unique_ptr<client::Client> NewClient(const TestDds& t, const std::string& id = "") {
  std::unique_ptr<client::Client> c;
  Status st = client::Client::Create(ClientOpts(t, id), &c);
  EXPECT_TRUE(st.ok()) << st.ToString();
  return c;
}

template <class Pred>
bool StatusWhere(client::Client& c, const std::string& id, double timeout_s, Pred pred,
                 msg::ServerStatus* out) {
  client::ServerInfo si;
  const bool ok = Eventually(timeout_s, [&] { return c.Server(id, &si) && pred(si.status); });
  *out = si.status;
  return ok;
}

// Sends `c` with client id `cid` and request id `rid` from `p`; true when
// its reply came within timeout_s (into *reply).
bool ControlAs(RawPeer& p, const std::string& cid, uint64_t rid, msg::Control c,
               msg::ControlReply* reply, double timeout_s = 3.0) {
  p.client_id = cid;
  p.request = rid - 1;
  return p.Control(c, reply, timeout_s).ok();
}

struct Served {
  TestDds t;
  server::ChildProcess srv;
  std::unique_ptr<client::Client> watcher;
  std::string id;
  client::ServerInfo si;
};

void StartOne(Served* s, const std::string& name, const std::string& body) {
  s->t = MakeTestDds(name);
  ASSERT_TRUE(StartServer(s->t, WriteServerConfig(s->t, "s", body), "server", &s->srv).ok());
  s->watcher = NewClient(s->t);
  s->id = testing::OnlyServerId(*s->watcher);
  ASSERT_FALSE(s->id.empty()) << s->srv.ReadLog();
  ASSERT_TRUE(s->watcher->Server(s->id, &s->si));
}

// ----------------------------------------------------------- finding 1 ----

// The reply writer used to keep one instance per client id forever (its
// limit: 256) and the dedup table one entry per id: after 256 ids a server
// answered nobody new. Now a reply instance is unregistered when its client
// goes quiet, leaves, or is the least recently used beyond
// reply_table_size, so 300 ids from three participants are all answered,
// and the table stays bounded.
TEST(HardeningTest, EveryClientIdIsAnsweredPastTheReplyWritersInstanceLimit) {
  Served s;
  StartOne(&s, "ids", "num_envs: 2\nreply_table_size: 64\nclient_quiet_s: 2\n");
  RawPeer peers[3];
  for (RawPeer& p : peers) ASSERT_TRUE(p.Init(s.t, s.si.status).ok());
  msg::Control pause;
  pause.command(msg::CONTROL_PAUSE);
  pause.env_ids({0});
  int answered = 0;
  for (int k = 0; k < 300; ++k) {
    msg::ControlReply rep;
    if (ControlAs(peers[k % 3], "id-" + std::to_string(k), 1, pause, &rep) && rep.ok()) {
      ++answered;
    } else {
      ADD_FAILURE() << "client id " << k << " got no reply";
      break;
    }
  }
  EXPECT_EQ(answered, 300);
  msg::ServerStatus st;
  ASSERT_TRUE(StatusWhere(
      *s.watcher, s.id, 5.0,
      [](const msg::ServerStatus& x) { return x.counters().controls_received() >= 300; }, &st));
  EXPECT_LE(st.counters().reply_instances(), 64u);
  EXPECT_EQ(st.counters().writes_failed(), 0u);
  // Quiet clients are aged out (client_quiet_s 2).
  ASSERT_TRUE(StatusWhere(
      *s.watcher, s.id, 10.0,
      [](const msg::ServerStatus& x) { return x.counters().reply_instances() == 0; }, &st))
      << "reply instances still held: " << st.counters().reply_instances();
  EXPECT_TRUE(s.srv.running());
  EXPECT_EQ(s.srv.Stop(5.0), 0) << s.srv.ReadLog();
}

// ----------------------------------------------------------- finding 2 ----

// Duplicates are recognised per (participant, client id): a client
// restarted with the same id is answered from request 1 again, and another
// participant's huge request id under that id does not mute it.
TEST(HardeningTest, ReusedClientIdsAreNeitherIgnoredNorMuted) {
  Served s;
  StartOne(&s, "dups", "num_envs: 1\n");
  msg::Control pause;
  pause.command(msg::CONTROL_PAUSE);
  msg::ControlReply rep;
  RawPeer a, b;
  ASSERT_TRUE(a.Init(s.t, s.si.status).ok());
  ASSERT_TRUE(b.Init(s.t, s.si.status).ok());
  ASSERT_TRUE(ControlAs(a, "planner", 1, pause, &rep)) << "first request";
  ASSERT_TRUE(ControlAs(b, "planner", ~0ull - 1, pause, &rep)) << "huge request id";
  EXPECT_TRUE(ControlAs(a, "planner", 2, pause, &rep)) << "muted by another peer's request id";
  {
    RawPeer restarted;  // a new participant: the same client id starts at 1
    ASSERT_TRUE(restarted.Init(s.t, s.si.status).ok());
    EXPECT_TRUE(ControlAs(restarted, "planner", 1, pause, &rep)) << "restarted client ignored";
  }
  // A retry (same participant, same request id) is answered again, once.
  EXPECT_TRUE(ControlAs(a, "planner", 2, pause, &rep)) << "retry not answered";
  EXPECT_EQ(s.srv.Stop(5.0), 0) << s.srv.ReadLog();
}

// SET_STAGE changes the curriculum of every env of the server: refused while
// another client owns one of them; its owner may.
TEST(HardeningTest, SetStageNeedsTheEnvsOwner) {
  Served s;
  StartOne(&s, "stage", "num_envs: 2\n");
  RawPeer owner, other;
  ASSERT_TRUE(owner.Init(s.t, s.si.status).ok());
  ASSERT_TRUE(other.Init(s.t, s.si.status).ok());
  msg::Control reset;
  reset.command(msg::CONTROL_RESET);
  reset.env_ids({0});
  msg::ControlReply rep;
  ASSERT_TRUE(ControlAs(owner, "learner", 1, reset, &rep));
  ASSERT_TRUE(rep.ok()) << rep.error();
  msg::Control stage;
  stage.command(msg::CONTROL_SET_STAGE);
  stage.stage(3);
  ASSERT_TRUE(ControlAs(other, "intruder", 1, stage, &rep));
  EXPECT_FALSE(rep.ok());
  EXPECT_NE(std::string(rep.error().c_str()).find("learner"), std::string::npos) << rep.error();
  ASSERT_TRUE(ControlAs(owner, "learner", 2, stage, &rep));
  EXPECT_TRUE(rep.ok()) << rep.error();
  EXPECT_EQ(s.srv.Stop(5.0), 0) << s.srv.ReadLog();
}

// takeover is never silent: the server logs and counts it, and a server with
// allow_takeover: false refuses it.
TEST(HardeningTest, TakeoverIsLoggedCountedAndCanBeRefused) {
  for (bool allow : {true, false}) {
    SCOPED_TRACE(allow ? "allowed" : "refused");
    Served s;
    StartOne(&s, allow ? "takeover-on" : "takeover-off",
             std::string("num_envs: 1\nallow_takeover: ") + (allow ? "true" : "false") + "\n");
    RawPeer owner, other;
    ASSERT_TRUE(owner.Init(s.t, s.si.status).ok());
    ASSERT_TRUE(other.Init(s.t, s.si.status).ok());
    msg::Control reset;
    reset.command(msg::CONTROL_RESET);
    msg::ControlReply rep;
    ASSERT_TRUE(ControlAs(owner, "owner", 1, reset, &rep));
    ASSERT_TRUE(rep.ok()) << rep.error();
    reset.takeover(true);
    ASSERT_TRUE(ControlAs(other, "taker", 1, reset, &rep));
    EXPECT_EQ(rep.ok(), allow) << rep.error();
    msg::ServerStatus st;
    ASSERT_TRUE(StatusWhere(
        *s.watcher, s.id, 5.0,
        [](const msg::ServerStatus& x) { return x.counters().controls_received() >= 2; }, &st));
    EXPECT_EQ(st.counters().takeovers(), allow ? 1u : 0u);
    ASSERT_FALSE(st.envs().empty());
    EXPECT_EQ(std::string(st.envs()[0].owner().c_str()), allow ? "taker" : "owner");
    EXPECT_EQ(s.srv.Stop(5.0), 0);
    const std::string log = s.srv.ReadLog();
    if (allow) {
      EXPECT_NE(log.find("takeover"), std::string::npos) << log;
    } else {
      EXPECT_NE(log.find("allow_takeover"), std::string::npos) << log;
    }
  }
}

std::string PrefixHex(const dds::GuidPrefix& p) {
  std::string s;
  char b[3];
  for (auto v : p) {
    std::snprintf(b, sizeof(b), "%02x", unsigned(v));
    s += b;
  }
  return s;
}

// A participant that takes the owner's GUID prefix and leaves used to get
// the owner dropped (its envs paused, ownership cleared). The server now
// waits client_lost_grace_s for the prefix to show signs of life (the real
// participant's next announcement, or a sample) before it drops anyone.
TEST(HardeningTest, ASpoofedPrefixThatLeavesDoesNotDropTheRealClient) {
  Served s;
  StartOne(&s, "spoof", "num_envs: 1\n");
  RawPeer owner;
  ASSERT_TRUE(owner.Init(s.t, s.si.status).ok());
  msg::Control reset;
  reset.command(msg::CONTROL_RESET);
  msg::ControlReply rep;
  ASSERT_TRUE(ControlAs(owner, "owner", 1, reset, &rep));
  ASSERT_TRUE(rep.ok()) << rep.error();
  msg::Observation o;
  ASSERT_TRUE(owner.WaitObs(0, ~0ull, 0, &o));
  const uint64_t ep = o.header().episode_id();

  server::ChildProcess spoof;
  const dds::GuidPrefix mine = dds::PrefixOf(owner.p->guid());
  ASSERT_TRUE(
      spoof
          .Start({NAVSAFE_SPOOF_PEER_EXE, PrefixHex(mine), std::to_string(s.t.domain), "1.5"}, {},
                 s.t.dir + "/spoof.log")
          .ok());
  int code = -1;
  ASSERT_TRUE(spoof.Wait(15.0, &code));
  ASSERT_EQ(code, 0) << spoof.ReadLog();
  std::this_thread::sleep_for(std::chrono::seconds(4));  // past any grace
  msg::ServerStatus st;
  ASSERT_TRUE(StatusWhere(
      *s.watcher, s.id, 5.0,
      [&](const msg::ServerStatus& x) { return x.heartbeat_seq() > s.si.status.heartbeat_seq(); },
      &st));
  EXPECT_EQ(st.counters().clients_lost(), 0u) << s.srv.ReadLog();
  ASSERT_FALSE(st.envs().empty());
  EXPECT_EQ(std::string(st.envs()[0].owner().c_str()), "owner");
  EXPECT_EQ(st.envs()[0].phase(), msg::PHASE_RUNNING);
  // And the owner still drives its env (re-sending while its writer is
  // re-matched).
  const bool stepped = Eventually(10.0, [&] {
    owner.Act(0, ep, 0, 0.2, 0.0);
    msg::Observation o1;
    return owner.WaitObs(0, ep, 1, &o1);
  });
  EXPECT_TRUE(stepped) << s.srv.ReadLog();
  EXPECT_EQ(s.srv.Stop(5.0), 0);
}

// ----------------------------------------------------------- finding 3 ----

// A participant floods foreign actions for the env a lockstep client drives
// (its server waits forever for actions). Foreign samples used to push the
// owner's action out of the reader's KEEP_LAST history and the client then
// waited for good. Every round must complete.
void FloodedLockstep(const std::string& name, bool batched, const std::string& qos_file,
                     bool expect_resends = false) {
  auto t = MakeTestDds(name);
  server::ChildProcess srv;
  const std::string cfg =
      WriteServerConfig(t, "s", "num_envs: 2\naction_timeout_s: 0\nauto_reset: true\n");
  std::vector<std::string> argv = {NAVSAFE_SERVER_EXE, "--config", cfg};
  std::map<std::string, std::string> env = {{"NAVSAFE_DOMAIN_ID", std::to_string(t.domain)},
                                            {"NAVSAFE_PARTITION", t.partition},
                                            {"NAVSAFE_TRANSPORT", "loopback"},
                                            {"NAVSAFE_SERVER_ID", ""}};
  if (!qos_file.empty()) env["NAVSAFE_QOS_FILE"] = qos_file;
  ASSERT_TRUE(srv.Start(argv, env, t.dir + "/server.log").ok());
  std::unique_ptr<client::Client> c;
  client::ClientOptions co = ClientOpts(t, "driver");
  co.action_resend_s = 1.0;
  ASSERT_TRUE(client::Client::Create(co, &c).ok());
  const std::string id = testing::OnlyServerId(*c);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  client::ServerInfo si;
  ASSERT_TRUE(c->Server(id, &si));
  client::AttachOptions ao;
  ao.batched = batched;
  ao.shm = false;
  ASSERT_TRUE(c->Attach({{id, 0}, {id, 1}}, ao).ok()) << srv.ReadLog();

  RawPeer flooder;
  ASSERT_TRUE(flooder.Init(t, si.status).ok());
  // The flooder answers the very observations the client answers (their
  // episode and step, published by the main thread after each round).
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> sent{0};
  std::atomic<uint64_t> ep[2], step[2];
  auto publish = [&] {
    for (int e = 0; e < 2; ++e) {
      ep[e] = c->result(e).header.episode_id();
      step[e] = c->result(e).header.step();
    }
  };
  publish();
  std::thread flood([&] {
    while (!stop) {
      for (uint32_t e = 0; e < 2; ++e) {
        flooder.Act(e, ep[e], uint32_t(step[e]), 0.0, 0.0);
        ++sent;
      }
    }
  });
  std::vector<Action> act(2, Action{0.3, 0.0});
  int rounds = 0;
  for (; rounds < 150; ++rounds) {
    Status st = c->Step(act.data(), 15.0);
    if (!st.ok()) {
      ADD_FAILURE() << "round " << rounds << ": " << st.ToString();
      break;
    }
    publish();
  }
  stop = true;
  flood.join();
  EXPECT_EQ(rounds, 150);
  EXPECT_GT(sent.load(), 1000u);
  msg::ServerStatus st;
  ASSERT_TRUE(StatusWhere(
      *c, id, 5.0, [](const msg::ServerStatus& x) { return x.counters().actions_foreign() > 0; },
      &st));
  std::printf("foreign actions %llu, client re-sends %llu\n",
              static_cast<unsigned long long>(st.counters().actions_foreign()),
              static_cast<unsigned long long>(c->stats().actions_resent));
  if (expect_resends) {
    EXPECT_GT(c->stats().actions_resent, 0u);
  }
  EXPECT_EQ(srv.Stop(5.0), 0) << srv.ReadLog();
}

TEST(HardeningTest, ForeignActionFloodDoesNotStallLockstepPerEnvTopic) {
  FloodedLockstep("flood-env", false, "");
}

TEST(HardeningTest, ForeignActionFloodDoesNotStallLockstepBatchTopic) {
  FloodedLockstep("flood-batch", true, "");
}

// With a reader history that loses the owner's action under the flood
// (KEEP_LAST 1 per instance; before issue 28 it was KEEP_LAST 8, which lost
// fewer), the client's re-send after ClientOptions.action_resend_s recovers
// every lost action: some are re-sent and every round completes.
TEST(HardeningTest, ClientResendsALostActionAndTheRoundCompletes) {
  FloodedLockstep("flood-resend", false,
                  std::string(NAVSAFE_SOURCE_DIR) + "/tests/server/data/keep_last_actions_qos.xml",
                  true);
}

}  // namespace
}  // namespace navsafe
