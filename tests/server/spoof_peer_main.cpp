// navsafe_test_spoof_peer PREFIX DOMAIN SECONDS: a DDS participant whose
// GUID prefix is PREFIX (24 hex digits, another participant's) joins DOMAIN
// on loopback, stays SECONDS and leaves cleanly. The hardening test uses it
// to check that a server does not drop a live client when a participant
// with the client's prefix goes away. A separate process: two participants
// of one process with one prefix would confuse Fast DDS's intra-process path.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include "navsafe/idl/dds_setup.h"

namespace fdds = eprosima::fastdds::dds;

int main(int argc, char** argv) {
  if (argc != 4 || std::string(argv[1]).size() != 24) {
    std::fprintf(stderr, "usage: %s PREFIX(24 hex) DOMAIN SECONDS\n", argv[0]);
    return 2;
  }
  navsafe::Status st = navsafe::dds::LoadQosProfiles("");
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  auto* f = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (f->get_participant_qos_from_profile("navsafe.participant.loopback", qos) !=
      eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    std::fprintf(stderr, "no loopback participant profile\n");
    return 1;
  }
  const std::string hex = argv[1];
  auto& prefix = qos.wire_protocol().prefix;
  for (int i = 0; i < 12; ++i) {
    prefix.value[i] = static_cast<eprosima::fastrtps::rtps::octet>(
        std::strtoul(hex.substr(size_t(2 * i), 2).c_str(), nullptr, 16));
  }
  qos.name("navsafe-spoof");
  fdds::DomainParticipant* p = f->create_participant(std::atoi(argv[2]), qos);
  if (p == nullptr) {
    std::fprintf(stderr, "create_participant failed\n");
    return 1;
  }
  std::printf("joined\n");
  std::fflush(stdout);
  std::this_thread::sleep_for(std::chrono::milliseconds(int(std::atof(argv[3]) * 1000)));
  f->delete_participant(p);
  std::printf("left\n");
  return 0;
}
