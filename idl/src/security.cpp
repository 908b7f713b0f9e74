#include "navsafe/idl/security.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include "navsafe/idl/dds_setup.h"
#include "navsafe/msg/protocol.h"
#include "security_openssl.h"

namespace navsafe {
namespace dds {

namespace {

const char* const kAllTopics[] = {kTopicServerStatus,    kTopicObservation,  kTopicObservationBatch,
                                  kTopicAction,          kTopicActionBatch,  kTopicWorldState,
                                  kTopicWorldStateBatch, kTopicEpisodeEvent, kTopicControl,
                                  kTopicControlReply};

}  // namespace

const std::vector<Role>& AllRoles() {
  static const std::vector<Role> v = {Role::kServer, Role::kLearner, Role::kPlanner,
                                      Role::kEvaluator, Role::kScheduler};
  return v;
}

const char* RoleName(Role r) {
  switch (r) {
    case Role::kNone:
      return "none";
    case Role::kServer:
      return "server";
    case Role::kLearner:
      return "learner";
    case Role::kPlanner:
      return "planner";
    case Role::kEvaluator:
      return "evaluator";
    case Role::kScheduler:
      return "scheduler";
  }
  return "?";
}

Status ParseRole(const std::string& name, Role* out) {
  for (Role r : AllRoles()) {
    if (name == RoleName(r)) {
      *out = r;
      return Status::Ok();
    }
  }
  return Status::InvalidArgument("unknown security role '" + name +
                                 "' (expected server, learner, planner, evaluator or scheduler)");
}

// docs/protocol.md §3's writer → reader column, per role. Every role reads
// navsafe/server_status (that is how servers are found); the server also
// reads it to check its id is free.
const std::vector<RolePermissions>& RolePermissionTable() {
  static const std::vector<RolePermissions> t = {
      {Role::kServer,
       {kTopicServerStatus, kTopicObservation, kTopicObservationBatch, kTopicWorldState,
        kTopicWorldStateBatch, kTopicEpisodeEvent, kTopicControlReply},
       {kTopicServerStatus, kTopicAction, kTopicActionBatch, kTopicControl},
       "navsafe-server: publishes what it simulates, reads actions and controls"},
      {Role::kLearner,
       {kTopicAction, kTopicActionBatch, kTopicControl},
       {kTopicServerStatus, kTopicObservation, kTopicObservationBatch, kTopicEpisodeEvent,
        kTopicControlReply},
       "navsafe-agent (train, play, actors): drives envs; may take over envs and set the "
       "curriculum stage"},
      {Role::kPlanner,
       {kTopicAction, kTopicActionBatch, kTopicControl},
       {kTopicServerStatus, kTopicObservation, kTopicObservationBatch, kTopicWorldState,
        kTopicWorldStateBatch, kTopicEpisodeEvent, kTopicControlReply},
       "navsafe-example-planner, your planner: drives free envs; no takeover, no SET_STAGE"},
      {Role::kEvaluator,
       {},
       {kTopicServerStatus, kTopicObservation, kTopicWorldState, kTopicWorldStateBatch,
        kTopicEpisodeEvent},
       "navsafe-eval live / benchmark: reads only"},
      {Role::kScheduler,
       {kTopicControl},
       {kTopicServerStatus, kTopicEpisodeEvent, kTopicControlReply},
       "navsafe-eval benchmark --schedule's control client: keep_owner RESETs only"},
  };
  return t;
}

namespace {

const RolePermissions* PermissionsOf(Role r) {
  for (const RolePermissions& p : RolePermissionTable()) {
    if (p.role == r) return &p;
  }
  return nullptr;
}

bool Lists(const std::vector<const char*>& v, const std::string& topic) {
  return std::any_of(v.begin(), v.end(), [&](const char* t) { return topic == t; });
}

std::string ReadAll(const std::string& path, bool* ok) {
  std::ifstream f(path, std::ios::binary);
  *ok = f.good();
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace

std::string RoleTableMarkdown() {
  auto list = [](const std::vector<const char*>& v) {
    std::string s;
    for (const char* t : v) s += (s.empty() ? "`" : ", `") + std::string(t) + "`";
    return s.empty() ? std::string("—") : s;
  };
  std::string md =
      "| role | certificate subject | publishes | subscribes | |\n"
      "|---|---|---|---|---|\n";
  for (const RolePermissions& p : RolePermissionTable()) {
    md += std::string("| ") + RoleName(p.role) + " | `" + SubjectOf(p.role) + "` | " +
          list(p.publish) + " | " + list(p.subscribe) + " | " + p.summary + " |\n";
  }
  return md;
}

bool MayPublish(Role r, const std::string& topic) {
  const RolePermissions* p = PermissionsOf(r);
  return p != nullptr && Lists(p->publish, topic);
}

bool MaySubscribe(Role r, const std::string& topic) {
  const RolePermissions* p = PermissionsOf(r);
  return p != nullptr && Lists(p->subscribe, topic);
}

std::string SubjectOf(Role r) {
  ssl::Name n = ssl::SubjectNameOf(r);
  return n ? ssl::Rfc2253(n.get()) : std::string();
}

SecurityFiles FilesOf(const std::string& dir_in, Role role) {
  std::error_code ec;
  std::filesystem::path dir = std::filesystem::absolute(dir_in, ec);
  if (ec) dir = dir_in;
  dir = dir.lexically_normal();
  SecurityFiles f;
  f.ca_cert = (dir / "ca" / "cert.pem").string();
  f.cert = (dir / RoleName(role) / "cert.pem").string();
  f.key = (dir / RoleName(role) / "key.pem").string();
  f.governance = (dir / "governance.p7s").string();
  f.permissions = (dir / "permissions.p7s").string();
  return f;
}

Status CheckSecurityFiles(const std::string& dir, Role role) {
  if (role == Role::kNone) {
    return Status::Internal("DDS Security is on but this process chose no security role");
  }
  const SecurityFiles f = FilesOf(dir, role);
  for (const std::string* p : {&f.ca_cert, &f.cert, &f.key, &f.governance, &f.permissions}) {
    bool ok = false;
    ReadAll(*p, &ok);
    if (!ok) {
      return Status::NotFound("DDS Security (" + dir + ", role " + RoleName(role) + "): '" + *p +
                              "' cannot be read (make the directory with `navsafe security "
                              "init DIR`)");
    }
  }
  ssl::Cert ca = ssl::ReadCert(f.ca_cert);
  if (!ca) return Status::Corrupt("'" + f.ca_cert + "' is not a PEM certificate");
  ssl::Cert cert = ssl::ReadCert(f.cert);
  if (!cert) return Status::Corrupt("'" + f.cert + "' is not a PEM certificate");
  ssl::Key key = ssl::ReadKey(f.key);
  if (!key) return Status::Corrupt("'" + f.key + "' is not a PEM private key");
  if (X509_check_private_key(cert.get(), key.get()) != 1) {
    return Status::Corrupt("'" + f.key + "' is not the key of '" + f.cert + "'");
  }
  const std::string why = ssl::VerifyCert(ca.get(), cert.get());
  if (!why.empty()) {
    return Status::Corrupt("'" + f.cert + "' is not valid under the CA '" + f.ca_cert +
                           "': " + why);
  }
  const std::string subject = ssl::Rfc2253(X509_get_subject_name(cert.get()));
  if (subject != SubjectOf(role)) {
    return Status::Corrupt("'" + f.cert + "' is the certificate of '" + subject +
                           "', not of role " + RoleName(role) + " ('" + SubjectOf(role) + "')");
  }
  for (const std::string* doc : {&f.governance, &f.permissions}) {
    const std::string err = ssl::VerifySmime(ca.get(), *doc);
    if (!err.empty()) {
      return Status::Corrupt("'" + *doc + "' is not signed by the CA '" + f.ca_cert + "': " + err);
    }
  }
  return Status::Ok();
}

Status ApplySecurity(const std::string& dir, Role role,
                     eprosima::fastdds::dds::DomainParticipantQos* qos) {
  NAVSAFE_RETURN_IF_ERROR(CheckSecurityFiles(dir, role));
  const SecurityFiles f = FilesOf(dir, role);
  auto& props = qos->properties().properties();
  auto add = [&](const char* name, const std::string& value) { props.emplace_back(name, value); };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + f.ca_cert);
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + f.cert);
  add("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + f.key);
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", "file://" + f.ca_cert);
  add("dds.sec.access.builtin.Access-Permissions.governance", "file://" + f.governance);
  add("dds.sec.access.builtin.Access-Permissions.permissions", "file://" + f.permissions);
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  return Status::Ok();
}

std::string GovernanceXml() {
  // One domain rule for every domain navsafe can use. Participants must
  // authenticate (allow_unauthenticated_participants false) and be granted
  // the domain (join access control). Discovery and liveliness are
  // encrypted, and so is every topic's payload (AES-GCM: a forged or altered
  // sample fails its authentication tag), each topic access controlled for
  // reading and writing. Submessages (metadata) and whole messages are not
  // protected: measured with navsafe-bench-dds --secure, SIGN or ENCRYPT
  // there made a lockstep round trip over shared memory 10x slower
  // (docs/performance.md), and the payload protection already keeps
  // outsiders from reading or writing samples.
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<!-- Generated by `navsafe security init` (idl/src/security.cpp); do not edit: the "
       "signed .p7s is what participants read. -->\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"omg_shared_ca_governance.xsd\">\n"
       "  <domain_access_rules>\n"
       "    <domain_rule>\n"
       "      <domains><id_range><min>0</min><max>232</max></id_range></domains>\n"
       "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
       "      <enable_join_access_control>true</enable_join_access_control>\n"
       "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
       "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
       "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
       "      <topic_access_rules>\n";
  for (const char* topic : kAllTopics) {
    x << "        <topic_rule>\n"
         "          <topic_expression>"
      << topic
      << "</topic_expression>\n"
         "          <enable_discovery_protection>true</enable_discovery_protection>\n"
         "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
         "          <enable_read_access_control>true</enable_read_access_control>\n"
         "          <enable_write_access_control>true</enable_write_access_control>\n"
         "          <metadata_protection_kind>NONE</metadata_protection_kind>\n"
         "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
         "        </topic_rule>\n";
  }
  x << "      </topic_access_rules>\n"
       "    </domain_rule>\n"
       "  </domain_access_rules>\n"
       "</dds>\n";
  return x.str();
}

std::string PermissionsXml(const std::string& not_before, const std::string& not_after) {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<!-- Generated by `navsafe security init` from RolePermissionTable() "
       "(idl/src/security.cpp); do not edit: the signed .p7s is what participants read. -->\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"omg_shared_ca_permissions.xsd\">\n"
       "  <permissions>\n";
  auto topics = [&](const char* tag, const std::vector<const char*>& v) {
    if (v.empty()) return;
    x << "          <" << tag << ">\n            <topics>\n";
    for (const char* t : v) x << "              <topic>" << t << "</topic>\n";
    // Every partition: P and P/<server id> (partition names are checked
    // against fnmatch patterns; "*" also matches '/').
    x << "            </topics>\n"
         "            <partitions><partition>*</partition></partitions>\n"
         "          </"
      << tag << ">\n";
  };
  for (const RolePermissions& p : RolePermissionTable()) {
    x << "    <grant name=\"navsafe_" << RoleName(p.role) << "\">\n"
      << "      <subject_name>" << SubjectOf(p.role) << "</subject_name>\n"
      << "      <validity><not_before>" << not_before << "</not_before><not_after>" << not_after
      << "</not_after></validity>\n"
      << "      <allow_rule>\n"
         "        <domains><id_range><min>0</min><max>232</max></id_range></domains>\n";
    topics("publish", p.publish);
    topics("subscribe", p.subscribe);
    x << "      </allow_rule>\n"
         "      <default>DENY</default>\n"
         "    </grant>\n";
  }
  x << "  </permissions>\n</dds>\n";
  return x.str();
}

std::array<uint8_t, 6> PrefixHashOf(Role r) {
  std::array<uint8_t, 6> out{};
  ssl::Name n = ssl::SubjectNameOf(r);
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (!n || X509_NAME_digest(n.get(), EVP_sha256(), md, &len) != 1 || len < 6) return out;
  // PKI-DH's adjust_participant_key: a leading 1 bit, then 47 bits of the
  // subject's SHA-256.
  out[0] = uint8_t(0x80 | (md[0] >> 1));
  for (int i = 1; i < 6; ++i) out[i] = uint8_t((md[i - 1] << 7) | (md[i] >> 1));
  return out;
}

Role RoleOfPrefix(const std::array<uint8_t, 12>& prefix) {
  struct Entry {
    Role role;
    std::array<uint8_t, 6> hash;
  };
  static const std::vector<Entry> table = [] {
    std::vector<Entry> t;
    for (Role r : AllRoles()) t.push_back({r, PrefixHashOf(r)});
    return t;
  }();
  for (const Entry& e : table) {
    if (std::equal(e.hash.begin(), e.hash.end(), prefix.begin())) return e.role;
  }
  return Role::kNone;
}

Status AuthorizeControl(Role role, const msg::Control& c) {
  const std::string who = std::string("role ") + RoleName(role) + " may not ";
  switch (role) {
    case Role::kLearner:
      return Status::Ok();
    case Role::kPlanner:
      if (c.command() == msg::CONTROL_SET_STAGE) {
        return Status::InvalidArgument(who + "set the curriculum stage (only the learner)");
      }
      if (c.takeover()) return Status::InvalidArgument(who + "take over envs (only the learner)");
      return Status::Ok();
    case Role::kScheduler:
      if (c.command() != msg::CONTROL_RESET || !c.keep_owner()) {
        return Status::InvalidArgument(who + "send command " + std::to_string(int(c.command())) +
                                       " (only keep_owner RESETs)");
      }
      if (c.takeover()) return Status::InvalidArgument(who + "take over envs (only the learner)");
      return Status::Ok();
    case Role::kNone:
      return Status::InvalidArgument(
          "the sender's identity is no navsafe role (its GUID prefix matches no role's "
          "certificate subject): it may not send controls");
    case Role::kServer:
    case Role::kEvaluator:
      break;
  }
  return Status::InvalidArgument(who + "send controls");
}

}  // namespace dds
}  // namespace navsafe
