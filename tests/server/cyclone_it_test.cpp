// Another DDS vendor on navsafe's own topics: examples/cyclone/navsafe_drive.c
// (Eclipse Cyclone DDS, types from protocol.idl by Cyclone's idlc: @final,
// XCDR1) finds a real-time navsafe-server, answers an env's observations
// and the server applies its commands (checked by the client and by an
// independent navsafe::client observer).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "test_support.h"

namespace navsafe {
namespace {

using testing::ClientOpts;
using testing::MakeTestDds;
using testing::StartServer;
using testing::WriteServerConfig;

#ifdef NAVSAFE_CYCLONE_NAVSAFE_DRIVE_EXE
TEST(CycloneIt, DrivesARealTimeEnvOverTheNavsafeTopics) {
  auto t = MakeTestDds("cyclone");
  const std::string cfg =
      WriteServerConfig(t, "rt", "num_envs: 3\nmode: MODE_REALTIME\ncommand_timeout_s: 0.5");
  server::ChildProcess srv;
  ASSERT_TRUE(StartServer(t, cfg, "server", &srv).ok());
  std::unique_ptr<client::Client> obs;
  ASSERT_TRUE(client::Client::Create(ClientOpts(t, "observer"), &obs).ok());
  const std::string id = testing::OnlyServerId(*obs, 30.0);
  ASSERT_FALSE(id.empty()) << srv.ReadLog();
  client::AttachOptions follow;
  follow.reset = false;
  follow.batched = false;
  ASSERT_TRUE(obs->Attach({{id, 2}}, follow).ok());

  // Loopback without multicast; a key hash in every dispose (docs/protocol.md §12).
  const std::string uri =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/>"
      "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
      "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>40"
      "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
      "<Internal><GenerateKeyhash>true</GenerateKeyhash></Internal></Domain></CycloneDDS>";
  server::ChildProcess cyc;
  ASSERT_TRUE(cyc.Start({NAVSAFE_CYCLONE_NAVSAFE_DRIVE_EXE, "--domain", std::to_string(t.domain),
                         "--partition", t.partition, "--env", "2", "--v", "0.25", "--w", "0.15",
                         "--seconds", "4"},
                        {{"CYCLONEDDS_URI", uri}}, t.dir + "/cyclone.log")
                  .ok());
  bool applied = false;
  uint64_t seq = 0;
  msg::StepHeader h;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(40);
  while (cyc.running() && std::chrono::steady_clock::now() < end) {
    if (obs->WaitObservation(0, 0.5, &seq, &h, nullptr).ok() &&
        h.action_source() == msg::ACTION_LATEST && std::fabs(h.applied_v_mps() - 0.25) < 1e-9 &&
        std::fabs(h.applied_w_radps() - 0.15) < 1e-9) {
      applied = true;
    }
  }
  int code = -1;
  ASSERT_TRUE(cyc.Wait(10.0, &code)) << cyc.ReadLog();
  EXPECT_EQ(code, 0) << cyc.ReadLog() << "\n--- server:\n" << srv.ReadLog();
  EXPECT_NE(cyc.ReadLog().find("APPLIED"), std::string::npos) << cyc.ReadLog();
  EXPECT_TRUE(applied) << "the server never applied the Cyclone client's command";
  EXPECT_EQ(srv.Stop(15.0), 0);
}
#else
TEST(CycloneIt, DISABLED_NeedsCycloneDds) {}  // examples/cyclone is not built here
#endif

}  // namespace
}  // namespace navsafe
