// DDS Security for navsafe (docs/security.md): the roles, what each may
// publish and subscribe (one table, kRolePermissions, from which the
// permissions document, the governance document and docs/security.md's
// table are made), the security properties of a participant, the role of a
// remote participant from its authenticated GUID prefix, and which control
// commands a role may send.
//
// Fast DDS 2.9's built-in plugins do the work: PKI-DH authentication,
// Access-Permissions access control (governance and permissions documents
// signed by the permissions CA), AES-GCM-GMAC crypto.
//
// Thread-safety: every function is thread-safe (no shared mutable state but
// a lazily built, immutable table of role hashes).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "navsafe/common/status.h"

namespace eprosima {
namespace fastdds {
namespace dds {
class DomainParticipantQos;
}  // namespace dds
}  // namespace fastdds
}  // namespace eprosima

namespace navsafe {
namespace msg {
class Control;
}  // namespace msg

namespace dds {

// Who a participant is. Each role has one certificate subject
// (SubjectOf) and one grant in the permissions document.
enum class Role {
  kNone,       // not chosen (a process that forgot to: CreateParticipant refuses)
  kServer,     // navsafe-server
  kLearner,    // navsafe-agent (training, play, the actors of a learn/act split)
  kPlanner,    // navsafe-example-planner and anyone's own planner
  kEvaluator,  // navsafe-eval (live, benchmark): reads only
  kScheduler,  // navsafe-eval benchmark --schedule's control client
};
// Every role but kNone, in table order.
const std::vector<Role>& AllRoles();
const char* RoleName(Role r);  // "server", "learner", ...; "none"
Status ParseRole(const std::string& name, Role* out);

// What a role may publish and subscribe (topic names of dds_setup.h), in
// every partition of every domain.
struct RolePermissions {
  Role role;
  std::vector<const char*> publish;
  std::vector<const char*> subscribe;
  const char* summary;  // one line for docs/security.md
};
const std::vector<RolePermissions>& RolePermissionTable();
// The table as docs/security.md shows it (Markdown; a test keeps the page
// equal to it).
std::string RoleTableMarkdown();
bool MayPublish(Role r, const std::string& topic);
bool MaySubscribe(Role r, const std::string& topic);

// The certificate subject of a role, RFC 2253 as in the permissions
// document: "CN=navsafe <role>,OU=<role>,O=navsafe".
std::string SubjectOf(Role r);

// A security directory as `navsafe security init` writes it.
struct SecurityFiles {
  std::string ca_cert;      // DIR/ca/cert.pem: identity and permissions CA
  std::string cert;         // DIR/<role>/cert.pem
  std::string key;          // DIR/<role>/key.pem
  std::string governance;   // DIR/governance.p7s (S/MIME, signed by the CA)
  std::string permissions;  // DIR/permissions.p7s (S/MIME, signed by the CA)
};
// Absolute paths of `dir`'s files for `role` (nothing is read).
SecurityFiles FilesOf(const std::string& dir, Role role);

// Reads and checks the files of `role` before Fast DDS sees them: each one
// present and readable, the certificates and key PEM, the certificate
// issued by the CA, in its validity period and matching the key, its
// subject the role's, both documents S/MIME signed by the CA. Errors name
// the file and what is wrong with it.
Status CheckSecurityFiles(const std::string& dir, Role role);

// Adds the DDS Security properties (PKI-DH, Access-Permissions,
// AES-GCM-GMAC) for `role`'s files in `dir` to `qos`. CheckSecurityFiles
// first.
Status ApplySecurity(const std::string& dir, Role role,
                     eprosima::fastdds::dds::DomainParticipantQos* qos);

// The documents (unsigned XML) made from RolePermissionTable(): the
// governance (no unauthenticated participant, every navsafe topic access
// controlled, data encrypted) and one permissions document with a grant per
// role, valid from `not_before` to `not_after` ("YYYY-MM-DDThh:mm:ss" UTC).
std::string GovernanceXml();
std::string PermissionsXml(const std::string& not_before, const std::string& not_after);

// The role of a remote participant from its GUID prefix. Under DDS Security
// the prefix's first 48 bits are 1 and 47 bits of the SHA-256 of the
// certificate's subject, checked by PKI-DH's handshake: a peer cannot
// authenticate with a prefix of another subject. kNone: no role's subject.
Role RoleOfPrefix(const std::array<uint8_t, 12>& prefix);
// The first 6 bytes of the GUID prefix PKI-DH derives from `r`'s subject
// (the 6th byte's lowest bit comes from the candidate GUID: masked).
std::array<uint8_t, 6> PrefixHashOf(Role r);

// Whether `role` may send control `c` (with security on): the learner any;
// a planner RESET / PAUSE / RESUME / RELEASE without takeover; the scheduler
// only keep_owner RESETs without takeover; the server, the evaluator and an
// unknown identity none. The error names the role and what it may not do.
Status AuthorizeControl(Role role, const msg::Control& c);

// ------------------------------------------------ making a directory --
struct InitOptions {
  int ca_days = 3650;       // validity of a new CA [days]
  int identity_days = 365;  // validity of each identity and of the permissions [days]
  bool reuse_ca = false;    // keep DIR/ca (rotate identities and documents only)
  bool force = false;       // replace an existing directory's CA as well
};
// Writes `dir` (created if needed): ca/{cert,key}.pem (a new EC P-256 CA
// unless reuse_ca), <role>/{cert,key}.pem for every role, governance.xml,
// permissions.xml and their S/MIME signed .p7s. Keys are mode 0600. Files
// are written to a temporary name and renamed. Refuses a directory that
// already has a CA unless reuse_ca or force.
Status InitSecurityDir(const std::string& dir, const InitOptions& opt);

}  // namespace dds
}  // namespace navsafe
