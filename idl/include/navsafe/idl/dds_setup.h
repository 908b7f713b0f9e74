// DDS set-up shared by the server, the clients and the benchmarks: topic
// names, QoS profile names (configs/qos/navsafe_qos.xml), participant
// creation from a profile with the domain, partition and transport of a
// DdsOptions, and small helpers for identities (server ids, GUID prefixes).
//
// Thread-safety: every function is thread-safe (LoadQosProfiles serialises
// itself; the Fast DDS factory is thread-safe).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "navsafe/common/status.h"
#include "navsafe/idl/safe_type.h"
#include "navsafe/idl/security.h"

namespace navsafe {
namespace dds {

namespace fdds = eprosima::fastdds::dds;

// ------------------------------------------------------------ topic names --
inline constexpr const char* kTopicObservation = "navsafe/observation";
inline constexpr const char* kTopicObservationBatch = "navsafe/observation_batch";
inline constexpr const char* kTopicAction = "navsafe/action";
inline constexpr const char* kTopicActionBatch = "navsafe/action_batch";
inline constexpr const char* kTopicWorldState = "navsafe/world_state";
inline constexpr const char* kTopicWorldStateBatch = "navsafe/world_state_batch";
inline constexpr const char* kTopicEpisodeEvent = "navsafe/episode_event";
inline constexpr const char* kTopicControl = "navsafe/control";
inline constexpr const char* kTopicControlReply = "navsafe/control_reply";
inline constexpr const char* kTopicServerStatus = "navsafe/server_status";

// ---------------------------------------------- QoS profiles (XML names) --
inline constexpr const char* kQosObservationWriter = "navsafe.observation.writer";
inline constexpr const char* kQosObservationReader = "navsafe.observation.reader";
inline constexpr const char* kQosActionWriter = "navsafe.action.writer";
inline constexpr const char* kQosActionReader = "navsafe.action.reader";
inline constexpr const char* kQosBatchWriter = "navsafe.batch.writer";
inline constexpr const char* kQosBatchReader = "navsafe.batch.reader";
// The server's action-batch reader (KEEP_ALL: see the QoS file).
inline constexpr const char* kQosActionBatchReader = "navsafe.action_batch.reader";
inline constexpr const char* kQosWorldStateWriter = "navsafe.world_state.writer";
inline constexpr const char* kQosWorldStateReader = "navsafe.world_state.reader";
inline constexpr const char* kQosWorldBatchWriter = "navsafe.world_state_batch.writer";
inline constexpr const char* kQosWorldBatchReader = "navsafe.world_state_batch.reader";
inline constexpr const char* kQosEpisodeEventWriter = "navsafe.episode_event.writer";
inline constexpr const char* kQosEpisodeEventReader = "navsafe.episode_event.reader";
inline constexpr const char* kQosControlWriter = "navsafe.control.writer";
inline constexpr const char* kQosControlReader = "navsafe.control.reader";
// Control replies (instances: server id x client id).
inline constexpr const char* kQosControlReplyWriter = "navsafe.control_reply.writer";
inline constexpr const char* kQosControlReplyReader = "navsafe.control_reply.reader";
inline constexpr const char* kQosStatusWriter = "navsafe.status.writer";
inline constexpr const char* kQosStatusReader = "navsafe.status.reader";

// Participant profile per transport choice.
enum class Transport {
  kShmUdp,     // shared memory + UDPv4 (default)
  kUdp,        // UDPv4 only
  kLoopback,   // shared memory + UDPv4 bound to 127.0.0.1 (tests)
  kDiscovery,  // Fast DDS Discovery Server client (shared memory + UDPv4)
};
const char* TransportName(Transport t);  // "shm_udp", "udp", "loopback", "discovery"
Status ParseTransport(const std::string& name, Transport* out);
std::string ParticipantProfile(Transport t);  // "navsafe.participant.<name>"

// Where and how a process joins the DDS world.
struct DdsOptions {
  int domain_id = 0;                  // 0..232 (UDP port mapping limit)
  std::string partition = "navsafe";  // experiment partition
  std::string qos_file;               // empty: NAVSAFE_DEFAULT_QOS_FILE
  Transport transport = Transport::kShmUdp;
  // Discovery Server locator "ip:port" (transport kDiscovery); server id 0's
  // GUID prefix (`fast-discovery-server -i 0`).
  std::string discovery_server = "127.0.0.1:11811";
  std::string participant_name = "navsafe";
  // Before this process's first shared-memory participant: remove the
  // shared-memory files that dead DDS processes left (CleanZombieShm).
  bool clean_zombie_shm = true;
  // DDS Security (docs/security.md): a directory made by `navsafe security
  // init`; empty = off (the domain is trusted). NAVSAFE_SECURITY overrides.
  std::string security_dir;
  // The identity this process uses under security: chosen by the process
  // (server, evaluator, planner, ...); where it is left kNone,
  // NAVSAFE_SECURITY_ROLE, else the library's default (navsafe::client:
  // learner).
  Role security_role = Role::kNone;
};

// Overrides `o` from the environment where set: NAVSAFE_DOMAIN_ID,
// NAVSAFE_PARTITION, NAVSAFE_QOS_FILE, NAVSAFE_TRANSPORT,
// NAVSAFE_DISCOVERY_SERVER, NAVSAFE_CLEAN_ZOMBIE_SHM (0 or 1),
// NAVSAFE_SECURITY (a directory), NAVSAFE_SECURITY_ROLE (a role name).
// Errors name the variable and the bad value.
Status ApplyEnvironment(DdsOptions* o);
// Range and syntax checks (domain id, partition characters, transport).
Status ValidateDdsOptions(const DdsOptions& o);

// Loads the QoS XML once per process and path (later calls with the same
// path are no-ops). Empty path = the compiled-in default.
Status LoadQosProfiles(const std::string& path);

// Creates a participant from the transport's profile with `o`'s domain and
// name (and discovery server). The listener (may be null) gets `mask`.
// With o.security_dir set, the participant authenticates as
// o.security_role (ApplySecurity); a missing or bad file is an error that
// names it.
Status CreateParticipant(const DdsOptions& o, fdds::DomainParticipantListener* listener,
                         const fdds::StatusMask& mask, fdds::DomainParticipant** out);
// Shared-memory files of Fast DDS processes that died without deleting their
// participants (SIGKILL, a crash): each participant's segment
// ("fastrtps_<16 hex>", ~2 MB of RAM in tmpfs) and its listening ports
// ("fastrtps_port<N>" with its mutex). A live owner holds an exclusive flock
// on the "_el" file beside each; a lock that can be taken marks a zombie,
// the same test as `fastdds shm clean`. Files younger than `min_age_s` are
// left alone (an owner between creating its lock file and locking it).
// Never touches other files; errors on single files are skipped.
struct ShmCleanResult {
  int segments_removed = 0;
  int ports_removed = 0;
  int channels_removed = 0;  // navsafe lockstep channels (shm_channel.h)
  int in_use = 0;            // kept: held by live processes, or too young to judge
  uint64_t bytes_freed = 0;
};
ShmCleanResult CleanZombieShm(const std::string& dir = "/dev/shm", double min_age_s = 10.0);

// Deletes every entity of `p` and `p` itself; null is a no-op.
void DeleteParticipant(fdds::DomainParticipant* p);

// Publisher / subscriber in one partition.
Status CreatePublisher(fdds::DomainParticipant* p, const std::string& partition,
                       fdds::Publisher** out);
Status CreateSubscriber(fdds::DomainParticipant* p, const std::string& partition,
                        fdds::Subscriber** out);
// Registers `type` (if its name is not yet registered) and creates or finds
// the topic `name`.
Status GetTopic(fdds::DomainParticipant* p, const char* name, fdds::TypeSupport type,
                fdds::Topic** out);
Status CreateWriter(fdds::Publisher* pub, fdds::Topic* topic, const char* profile,
                    fdds::DataWriterListener* listener, const fdds::StatusMask& mask,
                    fdds::DataWriter** out);
Status CreateReader(fdds::Subscriber* sub, fdds::TopicDescription* topic, const char* profile,
                    fdds::DataReaderListener* listener, const fdds::StatusMask& mask,
                    fdds::DataReader** out);

// Typed helper: GetTopic with a fresh TypeSupport of SafeType<PubSubType>
// (deserialisation errors reject the sample instead of throwing).
template <class PubSubType>
Status GetTopicOf(fdds::DomainParticipant* p, const char* name, fdds::Topic** out) {
  return GetTopic(p, name, fdds::TypeSupport(new SafeType<PubSubType>()), out);
}

// ------------------------------------------------------------ identities --
// Server ids: 1..47 characters of [A-Za-z0-9._-] (they also name the
// server's data partition, so no partition wildcards).
Status ValidateServerId(const std::string& id);
// "<host>-<pid>-<8 hex random>", host shortened and sanitised: unique per
// process, so replicas started from one config never clash.
std::string DeriveServerId();
// Partition of a server's data topics: "<experiment>/<server_id>".
std::string DataPartition(const std::string& experiment, const std::string& server_id);

// A participant's GUID prefix: identifies the process side of a sample.
using GuidPrefix = std::array<uint8_t, 12>;
GuidPrefix PrefixOf(const eprosima::fastrtps::rtps::GUID_t& guid);
GuidPrefix PrefixOf(const eprosima::fastrtps::rtps::InstanceHandle_t& handle);
std::string PrefixToString(const GuidPrefix& p);

// The per-server data topics (docs/protocol.md §2), created or found on `p`
// with their types registered. Server and client use the same set.
struct DataTopics {
  fdds::Topic* observation = nullptr;
  fdds::Topic* observation_batch = nullptr;
  fdds::Topic* action = nullptr;
  fdds::Topic* action_batch = nullptr;
  fdds::Topic* world_state = nullptr;
  fdds::Topic* world_state_batch = nullptr;
  fdds::Topic* episode_event = nullptr;
  fdds::Topic* control = nullptr;
  fdds::Topic* control_reply = nullptr;
};
Status GetDataTopics(fdds::DomainParticipant* p, DataTopics* out);

// Listeners shared by the server and the client.
//
// Forwards a writer's publication matches, per reader participant, to
// `owner->OnMatched(matched, prefix, change)` (`matched` counts the readers
// of each participant; the owner updates it under its own lock).
template <class Owner>
class PublicationMatchForwarder : public fdds::DataWriterListener {
 public:
  PublicationMatchForwarder(Owner* owner, std::map<GuidPrefix, int>* matched)
      : owner_(owner), matched_(matched) {}
  void on_publication_matched(fdds::DataWriter*,
                              const fdds::PublicationMatchedStatus& st) override {
    owner_->OnMatched(matched_, PrefixOf(st.last_subscription_handle), st.current_count_change);
  }

 private:
  Owner* owner_;
  std::map<GuidPrefix, int>* matched_;
};

// Forwards the loss of a remote participant (removed, or its lease expired)
// to `owner->OnParticipantLost(prefix)`.
template <class Owner>
class ParticipantLossForwarder : public fdds::DomainParticipantListener {
 public:
  explicit ParticipantLossForwarder(Owner* owner) : owner_(owner) {}
  void on_participant_discovery(
      fdds::DomainParticipant*,
      eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using I = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
    if (info.status == I::REMOVED_PARTICIPANT || info.status == I::DROPPED_PARTICIPANT) {
      owner_->OnParticipantLost(PrefixOf(info.info.m_guid));
    }
  }

 private:
  Owner* owner_;
};

// A random 64-bit value from the OS (server instance nonce, ids).
uint64_t RandomU64();
// Wall-clock time [ns since the epoch] and a monotonic clock [ns].
uint64_t WallTimeNs();
int64_t MonotonicNs();

}  // namespace dds
}  // namespace navsafe
