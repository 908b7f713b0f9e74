// The evaluator's DDS source and server ids from the wire (issue 28 item
// 6): a participant on the partition publishes server statuses, one with a
// protocol-conform id and one whose id carries markup. The evaluator keeps
// the first and drops the second as malformed, so it never reaches the
// results or the live page. Real participants on loopback, in a domain and
// partition of this test; every wait bounded.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "navsafe/evaluator/dds_source.h"
#include "navsafe/evaluator/evaluator.h"
#include "navsafe/idl/dds_setup.h"
#include "navsafe/msg/protocol.h"
#include "navsafe/msg/protocolPubSubTypes.h"

namespace navsafe {
namespace eval {
namespace {

namespace fdds = eprosima::fastdds::dds;

TEST(DdsSourceIds, AServerIdWithMarkupIsDroppedAsMalformed) {
  dds::DdsOptions o;
  o.domain_id = 10 + int((::getpid() * 17 + 3) % 200);
  o.partition = "source-ids-" + std::to_string(::getpid());
  ASSERT_TRUE(dds::ParseTransport("loopback", &o.transport).ok());
  o.participant_name = "navsafe-test-status-writer";
  fdds::DomainParticipant* p = nullptr;
  ASSERT_TRUE(dds::CreateParticipant(o, nullptr, fdds::StatusMask::none(), &p).ok());
  fdds::Topic* topic = nullptr;
  ASSERT_TRUE(
      dds::GetTopicOf<msg::ServerStatusPubSubType>(p, dds::kTopicServerStatus, &topic).ok());
  fdds::Publisher* pub = nullptr;
  ASSERT_TRUE(dds::CreatePublisher(p, o.partition, &pub).ok());
  fdds::DataWriter* w = nullptr;
  ASSERT_TRUE(
      dds::CreateWriter(pub, topic, dds::kQosStatusWriter, nullptr, fdds::StatusMask::none(), &w)
          .ok());

  Evaluator ev{EvaluatorConfig()};
  ASSERT_TRUE(ev.Open().ok());
  DdsSourceOptions so;
  so.dds = o;
  so.dds.participant_name = "navsafe-eval";
  so.apply_environment = false;
  std::unique_ptr<DdsSource> src;
  ASSERT_TRUE(DdsSource::Create(so, &ev, nullptr, &src).ok());

  const std::string good = "good-server", bad = "x<img src=x onerror=alert(1)>";
  ASSERT_FALSE(dds::ValidateServerId(bad).ok());
  msg::ServerStatus s;
  s.instance(7);
  s.state(msg::SERVER_RUNNING);
  s.dt_s(0.1);
  bool seen_good = false;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < until) {
    for (const std::string& id : {good, bad}) {
      s.server_id(id);
      w->write(&s);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    src->Poll();
    for (const DdsServerView& v : src->Servers()) seen_good = seen_good || v.server_id == good;
    if (seen_good && src->stats().malformed > 0) break;
  }
  EXPECT_TRUE(seen_good) << "the conforming server was never seen";
  EXPECT_GT(src->stats().malformed, 0);
  for (const DdsServerView& v : src->Servers()) EXPECT_NE(v.server_id, bad);
  src.reset();
  dds::DeleteParticipant(p);
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
