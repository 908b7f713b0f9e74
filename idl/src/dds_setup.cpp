#include "navsafe/idl/dds_setup.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <set>
#include <vector>

#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>

#include <spdlog/spdlog.h>

#include "navsafe/msg/protocolPubSubTypes.h"

namespace navsafe {
namespace dds {

using eprosima::fastrtps::rtps::GUID_t;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::types::ReturnCode_t;

const char* TransportName(Transport t) {
  switch (t) {
    case Transport::kShmUdp:
      return "shm_udp";
    case Transport::kUdp:
      return "udp";
    case Transport::kLoopback:
      return "loopback";
    case Transport::kDiscovery:
      return "discovery";
  }
  return "?";
}

Status ParseTransport(const std::string& name, Transport* out) {
  for (Transport t :
       {Transport::kShmUdp, Transport::kUdp, Transport::kLoopback, Transport::kDiscovery}) {
    if (name == TransportName(t)) {
      *out = t;
      return Status::Ok();
    }
  }
  return Status::InvalidArgument("unknown transport '" + name +
                                 "' (expected shm_udp, udp, loopback or discovery)");
}

std::string ParticipantProfile(Transport t) {
  return std::string("navsafe.participant.") + TransportName(t);
}

namespace {

bool ParseInt(const std::string& s, long lo, long hi, long* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (errno != 0 || end == nullptr || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

bool ValidPartitionChars(const std::string& s) {
  for (char c : s) {
    const bool ok =
        std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-' || c == '/';
    if (!ok) return false;
  }
  return true;
}

// "ip:port" → locator; false on syntax errors.
bool ParseLocator(const std::string& s, eprosima::fastrtps::rtps::Locator_t* loc) {
  const size_t colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  long port = 0;
  if (!ParseInt(s.substr(colon + 1), 1, 65535, &port)) return false;
  const std::string ip = s.substr(0, colon);
  if (!eprosima::fastrtps::rtps::IPLocator::isIPv4(ip)) return false;
  loc->kind = LOCATOR_KIND_UDPv4;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(*loc, ip);
  loc->port = static_cast<uint32_t>(port);
  return true;
}

}  // namespace

Status ApplyEnvironment(DdsOptions* o) {
  if (const char* v = std::getenv("NAVSAFE_DOMAIN_ID"); v != nullptr && *v != '\0') {
    long d = 0;
    if (!ParseInt(v, 0, 232, &d)) {
      return Status::InvalidArgument(std::string("NAVSAFE_DOMAIN_ID='") + v +
                                     "' is not a domain id in [0, 232]");
    }
    o->domain_id = static_cast<int>(d);
  }
  if (const char* v = std::getenv("NAVSAFE_PARTITION"); v != nullptr && *v != '\0') {
    o->partition = v;
  }
  if (const char* v = std::getenv("NAVSAFE_QOS_FILE"); v != nullptr && *v != '\0') {
    o->qos_file = v;
  }
  if (const char* v = std::getenv("NAVSAFE_TRANSPORT"); v != nullptr && *v != '\0') {
    Status st = ParseTransport(v, &o->transport);
    if (!st.ok()) return Status::InvalidArgument("NAVSAFE_TRANSPORT: " + st.message());
  }
  if (const char* v = std::getenv("NAVSAFE_DISCOVERY_SERVER"); v != nullptr && *v != '\0') {
    o->discovery_server = v;
  }
  if (const char* v = std::getenv("NAVSAFE_CLEAN_ZOMBIE_SHM"); v != nullptr && *v != '\0') {
    const std::string b = v;
    if (b != "0" && b != "1") {
      return Status::InvalidArgument("NAVSAFE_CLEAN_ZOMBIE_SHM='" + b + "': must be 0 or 1");
    }
    o->clean_zombie_shm = b == "1";
  }
  if (const char* v = std::getenv("NAVSAFE_SECURITY"); v != nullptr && *v != '\0') {
    o->security_dir = v;
  }
  // The role only where the process left it open (a planner of one's own
  // on navsafe::client, which otherwise joins as a learner).
  if (const char* v = std::getenv("NAVSAFE_SECURITY_ROLE");
      v != nullptr && *v != '\0' && o->security_role == Role::kNone) {
    Status st = ParseRole(v, &o->security_role);
    if (!st.ok()) return Status::InvalidArgument("NAVSAFE_SECURITY_ROLE: " + st.message());
  }
  return ValidateDdsOptions(*o);
}

Status ValidateDdsOptions(const DdsOptions& o) {
  if (o.domain_id < 0 || o.domain_id > 232) {
    return Status::InvalidArgument("dds.domain_id " + std::to_string(o.domain_id) +
                                   " is out of [0, 232]");
  }
  if (o.partition.empty() || o.partition.size() > 79 || !ValidPartitionChars(o.partition)) {
    return Status::InvalidArgument("dds.partition '" + o.partition +
                                   "' must be 1..79 characters of [A-Za-z0-9._/-]");
  }
  if (o.transport == Transport::kDiscovery) {
    eprosima::fastrtps::rtps::Locator_t loc;
    if (!ParseLocator(o.discovery_server, &loc)) {
      return Status::InvalidArgument("dds.discovery_server '" + o.discovery_server +
                                     "' is not an IPv4 'address:port'");
    }
  }
  return Status::Ok();
}

Status LoadQosProfiles(const std::string& path_in) {
  static std::mutex mu;
  static std::set<std::string> loaded;
  const std::string path = path_in.empty() ? std::string(NAVSAFE_DEFAULT_QOS_FILE) : path_in;
  std::lock_guard<std::mutex> lock(mu);
  if (loaded.count(path) != 0) return Status::Ok();
  std::ifstream probe(path);
  if (!probe.good()) return Status::NotFound("QoS profile file '" + path + "' cannot be read");
  auto rc = fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path);
  if (rc != ReturnCode_t::RETCODE_OK) {
    return Status::Corrupt("QoS profile file '" + path + "' is not valid Fast DDS XML");
  }
  loaded.insert(path);
  return Status::Ok();
}

namespace {

bool AllHex(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isxdigit(uint8_t(c)); });
}

bool AllDigits(const std::string& s) {
  return !s.empty() && s.size() <= 5 &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(uint8_t(c)); });
}

// Opens `lock` (an "_el" file) and takes its exclusive lock when the file
// is old enough and no process holds the lock: returns the descriptor that
// holds it; -1 when the file is kept (in use, too young, not a plain file),
// -2 when it is gone. The caller removes the files, then closes it, so no
// new owner can lock the files between the test and their removal.
int LockZombie(const std::string& lock, double min_age_s) {
  struct stat st {};
  if (::stat(lock.c_str(), &st) != 0) return -2;
  if (!S_ISREG(st.st_mode)) return -1;
  const double age = double(std::time(nullptr)) - double(st.st_mtime);
  if (age < min_age_s) return -1;
  const int fd = ::open(lock.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return -1;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

uint64_t RemoveFile(const std::string& path) {
  struct stat st {};
  const uint64_t size = ::lstat(path.c_str(), &st) == 0 ? uint64_t(st.st_size) : 0;
  return ::unlink(path.c_str()) == 0 ? size : 0;
}

}  // namespace

ShmCleanResult CleanZombieShm(const std::string& dir, double min_age_s) {
  ShmCleanResult r;
  std::error_code ec;
  std::vector<std::string> locks, channels;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() > 12 && name.rfind("fastrtps_", 0) == 0 &&
        name.compare(name.size() - 3, 3, "_el") == 0) {
      locks.push_back(name);
    } else if (name.rfind("navsafe-", 0) == 0) {
      channels.push_back(name);
    }
  }
  for (const std::string& lock : locks) {
    const std::string base = lock.substr(0, lock.size() - 3);  // fastrtps_<id>
    const std::string id = base.substr(9);
    const bool port = id.rfind("port", 0) == 0 && AllDigits(id.substr(4));
    const bool segment = id.size() == 16 && AllHex(id);
    if (!port && !segment) continue;
    const int fd = LockZombie(dir + "/" + lock, min_age_s);
    if (fd < 0) {
      if (fd == -1) ++r.in_use;
      continue;
    }
    r.bytes_freed += RemoveFile(dir + "/" + base);
    if (port) r.bytes_freed += RemoveFile(dir + "/sem." + base + "_mutex");
    RemoveFile(dir + "/" + lock);
    ::close(fd);  // releases the lock of the now nameless file
    ++(port ? r.ports_removed : r.segments_removed);
  }
  // navsafe-servers' lockstep channels (shm_channel.h): the server holds a
  // shared flock on each of its segments for its lifetime, whatever PID
  // namespace it runs in.
  for (const std::string& name : channels) {
    const int fd = LockZombie(dir + "/" + name, min_age_s);
    if (fd < 0) {
      if (fd == -1) ++r.in_use;
      continue;
    }
    r.bytes_freed += RemoveFile(dir + "/" + name);
    ::close(fd);
    ++r.channels_removed;
  }
  return r;
}

Status CreateParticipant(const DdsOptions& o, fdds::DomainParticipantListener* listener,
                         const fdds::StatusMask& mask, fdds::DomainParticipant** out) {
  *out = nullptr;
  NAVSAFE_RETURN_IF_ERROR(ValidateDdsOptions(o));
  NAVSAFE_RETURN_IF_ERROR(LoadQosProfiles(o.qos_file));
  if (o.clean_zombie_shm && o.transport != Transport::kUdp) {
    static std::once_flag once;
    std::call_once(once, [] {
      const ShmCleanResult c = CleanZombieShm();
      if (c.segments_removed + c.ports_removed + c.channels_removed > 0) {
        spdlog::info(
            "removed {} shared-memory segment(s), {} port(s) and {} lockstep channel(s) "
            "({:.1f} MB) left by dead processes",
            c.segments_removed, c.ports_removed, c.channels_removed, double(c.bytes_freed) / 1e6);
      }
    });
  }
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  const std::string profile = ParticipantProfile(o.transport);
  if (factory->get_participant_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    return Status::NotFound("participant profile '" + profile + "' is missing from the QoS file");
  }
  qos.name(o.participant_name);
  if (!o.security_dir.empty()) {
    NAVSAFE_RETURN_IF_ERROR(ApplySecurity(o.security_dir, o.security_role, &qos));
  }
  if (o.transport == Transport::kDiscovery) {
    // The profile names the discovery server of id 0; the address comes from
    // the options so that deployments need not edit the XML.
    auto& dc = qos.wire_protocol().builtin.discovery_config;
    eprosima::fastrtps::rtps::Locator_t loc;
    ParseLocator(o.discovery_server, &loc);  // validated above
    eprosima::fastdds::rtps::RemoteServerAttributes server;
    server.ReadguidPrefix("44.53.00.5f.45.50.52.4f.53.49.4d.41");
    server.metatrafficUnicastLocatorList.push_back(loc);
    dc.m_DiscoveryServers.clear();
    dc.m_DiscoveryServers.push_back(server);
  }
  // User data on a random port offset: a restarted process must not
  // inherit the user-data ports (in particular the shared-memory port) of
  // the process it replaces — a peer that still maps the dead process's
  // segment would keep writing into it (seen as a restarted server that
  // never got its first control). Fast DDS computes every locator itself
  // (SHM locators carry a host id), only the offset moves: user unicast
  // port = 7400 + 250·domain + offsetd3 + 2·participant id, offsetd3 odd in
  // [13, 249] instead of 11 (odd, so it never meets a metatraffic port);
  // discovery keeps the well-known ports.
  std::random_device rd;
  auto& port = qos.wire_protocol().port;
  const int base = int(port.portBase) + int(port.domainIDGain) * o.domain_id;
  const int room = 65535 - base - int(port.participantIDGain) * 64;
  const int max_offset = std::min(249, room);
  // Discovery (metatraffic) over UDP only, on the well-known ports (port 0:
  // Fast DDS fills it in): a restarted peer's shared-memory discovery port
  // could be a dead process's segment that some peers still map, so the
  // new process would never learn their endpoints; kernel sockets have no
  // such state.
  if (o.transport != Transport::kDiscovery) {
    auto& meta = qos.wire_protocol().builtin.metatrafficUnicastLocatorList;
    meta.clear();
    eprosima::fastrtps::rtps::Locator_t udp;
    udp.kind = LOCATOR_KIND_UDPv4;
    udp.port = 0;
    if (o.transport == Transport::kLoopback) {
      eprosima::fastrtps::rtps::IPLocator::setIPv4(udp, "127.0.0.1");
    }
    meta.push_back(udp);
  }
  fdds::DomainParticipant* p = nullptr;
  for (int attempt = 0; attempt < 4 && p == nullptr; ++attempt) {
    if (max_offset >= 13) {
      const int span = (max_offset - 13) / 2 + 1;
      port.offsetd3 = uint16_t(13 + 2 * int(rd() % unsigned(span)));
    }
    p = factory->create_participant(o.domain_id, qos, listener, mask);
  }
  if (p == nullptr) {
    return Status::Unavailable("cannot create a DDS participant in domain " +
                               std::to_string(o.domain_id) + " with profile '" + profile + "'" +
                               (o.security_dir.empty()
                                    ? std::string()
                                    : std::string(" and DDS Security (") + o.security_dir +
                                          ", role " + RoleName(o.security_role) + ")"));
  }
  if (!o.security_dir.empty()) {
    spdlog::info("DDS Security on: participant '{}' joins as role {} ({})", o.participant_name,
                 RoleName(o.security_role), o.security_dir);
  }
  *out = p;
  return Status::Ok();
}

void DeleteParticipant(fdds::DomainParticipant* p) {
  if (p == nullptr) return;
  p->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
}

Status CreatePublisher(fdds::DomainParticipant* p, const std::string& partition,
                       fdds::Publisher** out) {
  fdds::PublisherQos qos = p->get_default_publisher_qos();
  qos.partition().clear();
  qos.partition().push_back(partition.c_str());
  *out = p->create_publisher(qos, nullptr, fdds::StatusMask::none());
  if (*out == nullptr) return Status::Internal("cannot create a publisher in '" + partition + "'");
  return Status::Ok();
}

Status CreateSubscriber(fdds::DomainParticipant* p, const std::string& partition,
                        fdds::Subscriber** out) {
  fdds::SubscriberQos qos = p->get_default_subscriber_qos();
  qos.partition().clear();
  qos.partition().push_back(partition.c_str());
  *out = p->create_subscriber(qos, nullptr, fdds::StatusMask::none());
  if (*out == nullptr) return Status::Internal("cannot create a subscriber in '" + partition + "'");
  return Status::Ok();
}

Status GetTopic(fdds::DomainParticipant* p, const char* name, fdds::TypeSupport type,
                fdds::Topic** out) {
  const std::string type_name = type.get_type_name();
  if (p->find_type(type_name).empty()) {
    if (type.register_type(p) != ReturnCode_t::RETCODE_OK) {
      return Status::Internal("cannot register DDS type " + type_name);
    }
  }
  if (fdds::TopicDescription* d = p->lookup_topicdescription(name)) {
    *out = dynamic_cast<fdds::Topic*>(d);
    if (*out == nullptr) return Status::Internal(std::string("'") + name + "' is not a topic");
    return Status::Ok();
  }
  *out = p->create_topic(name, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (*out == nullptr) return Status::Internal(std::string("cannot create topic ") + name);
  return Status::Ok();
}

Status CreateWriter(fdds::Publisher* pub, fdds::Topic* topic, const char* profile,
                    fdds::DataWriterListener* listener, const fdds::StatusMask& mask,
                    fdds::DataWriter** out) {
  *out = pub->create_datawriter_with_profile(topic, profile, listener, mask);
  if (*out == nullptr) {
    return Status::Internal(std::string("cannot create a writer on ") + topic->get_name() +
                            " with profile '" + profile + "'");
  }
  return Status::Ok();
}

Status CreateReader(fdds::Subscriber* sub, fdds::TopicDescription* topic, const char* profile,
                    fdds::DataReaderListener* listener, const fdds::StatusMask& mask,
                    fdds::DataReader** out) {
  *out = sub->create_datareader_with_profile(topic, profile, listener, mask);
  if (*out == nullptr) {
    return Status::Internal(std::string("cannot create a reader on ") + topic->get_name() +
                            " with profile '" + profile + "'");
  }
  return Status::Ok();
}

Status ValidateServerId(const std::string& id) {
  if (id.empty() || id.size() > 47) {
    return Status::InvalidArgument("server id '" + id + "' must have 1..47 characters");
  }
  for (char c : id) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
    if (!ok) {
      return Status::InvalidArgument("server id '" + id + "' may only contain [A-Za-z0-9._-]");
    }
  }
  return Status::Ok();
}

std::atomic<uint64_t>& MalformedSampleCounter() {
  static std::atomic<uint64_t> n{0};
  return n;
}

uint64_t RandomU64() {
  std::random_device rd;
  return (uint64_t(rd()) << 32) ^ uint64_t(rd()) ^
         uint64_t(std::chrono::steady_clock::now().time_since_epoch().count());
}

std::string DeriveServerId() {
  char host[256] = {0};
  if (gethostname(host, sizeof(host) - 1) != 0) std::snprintf(host, sizeof(host), "host");
  std::string h;
  for (const char* c = host; *c != '\0' && h.size() < 24; ++c) {
    const unsigned char u = static_cast<unsigned char>(*c);
    h.push_back(std::isalnum(u) || *c == '-' || *c == '_' ? *c : '_');
  }
  if (h.empty()) h = "host";
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%s-%d-%08x", h.c_str(), static_cast<int>(getpid()),
                static_cast<unsigned>(RandomU64() & 0xffffffffu));
  return buf;
}

std::string DataPartition(const std::string& experiment, const std::string& server_id) {
  return experiment + "/" + server_id;
}

GuidPrefix PrefixOf(const GUID_t& guid) {
  GuidPrefix p;
  for (size_t i = 0; i < p.size(); ++i) p[i] = guid.guidPrefix.value[i];
  return p;
}

GuidPrefix PrefixOf(const InstanceHandle_t& handle) {
  GUID_t guid;
  eprosima::fastrtps::rtps::iHandle2GUID(guid, handle);
  return PrefixOf(guid);
}

std::string PrefixToString(const GuidPrefix& p) {
  std::string s;
  char b[4];
  for (size_t i = 0; i < p.size(); ++i) {
    std::snprintf(b, sizeof(b), i == 0 ? "%02x" : ".%02x", p[i]);
    s += b;
  }
  return s;
}

uint64_t WallTimeNs() {
  return uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count());
}

int64_t MonotonicNs() {
  return int64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                     std::chrono::steady_clock::now().time_since_epoch())
                     .count());
}

Status GetDataTopics(fdds::DomainParticipant* p, DataTopics* t) {
  NAVSAFE_RETURN_IF_ERROR(
      GetTopicOf<msg::ObservationPubSubType>(p, kTopicObservation, &t->observation));
  NAVSAFE_RETURN_IF_ERROR(GetTopicOf<msg::ObservationBatchPubSubType>(p, kTopicObservationBatch,
                                                                      &t->observation_batch));
  NAVSAFE_RETURN_IF_ERROR(GetTopicOf<msg::ActionPubSubType>(p, kTopicAction, &t->action));
  NAVSAFE_RETURN_IF_ERROR(
      GetTopicOf<msg::ActionBatchPubSubType>(p, kTopicActionBatch, &t->action_batch));
  NAVSAFE_RETURN_IF_ERROR(
      GetTopicOf<msg::WorldStatePubSubType>(p, kTopicWorldState, &t->world_state));
  NAVSAFE_RETURN_IF_ERROR(
      GetTopicOf<msg::WorldStateBatchPubSubType>(p, kTopicWorldStateBatch, &t->world_state_batch));
  NAVSAFE_RETURN_IF_ERROR(
      GetTopicOf<msg::EpisodeEventPubSubType>(p, kTopicEpisodeEvent, &t->episode_event));
  NAVSAFE_RETURN_IF_ERROR(GetTopicOf<msg::ControlPubSubType>(p, kTopicControl, &t->control));
  return GetTopicOf<msg::ControlReplyPubSubType>(p, kTopicControlReply, &t->control_reply);
}

}  // namespace dds
}  // namespace navsafe
