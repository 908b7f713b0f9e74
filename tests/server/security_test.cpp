// DDS Security without a network: the role table against docs/protocol.md
// and docs/security.md, the documents generated from it, the directory
// `navsafe security init` writes (through InitSecurityDir), the errors a bad
// file gets, and which controls each role may send.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "navsafe/idl/dds_setup.h"
#include "navsafe/idl/security.h"
#include "navsafe/msg/protocol.h"
#include "test_support.h"

namespace navsafe {
namespace dds {
namespace {

namespace fs = std::filesystem;

std::string Read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void Write(const std::string& path, const std::string& data) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << data;
}

// docs/protocol.md §3: topic -> "writer → reader" text.
std::map<std::string, std::string> ProtocolTopics() {
  std::map<std::string, std::string> m;
  std::istringstream in(Read(std::string(NAVSAFE_SOURCE_DIR) + "/docs/protocol.md"));
  const std::regex row(R"(^\| `(navsafe/[a-z_]+)` \|.*\| ([a-z]+) → [^|]*\|\s*$)");
  for (std::string line; std::getline(in, line);) {
    std::smatch mt;
    if (std::regex_match(line, mt, row)) m.emplace(mt[1], mt[2]);
  }
  return m;
}

TEST(SecurityTable, FollowsTheProtocolsWriterColumn) {
  const auto topics = ProtocolTopics();
  ASSERT_EQ(topics.size(), 10u) << "docs/protocol.md §3's topic table changed shape";
  const std::vector<Role> clients = {Role::kLearner, Role::kPlanner, Role::kEvaluator,
                                     Role::kScheduler};
  for (const auto& [topic, writer] : topics) {
    if (writer == "server") {
      EXPECT_TRUE(MayPublish(Role::kServer, topic)) << topic;
      for (Role r : clients) EXPECT_FALSE(MayPublish(r, topic)) << RoleName(r) << " " << topic;
    } else {
      ASSERT_EQ(writer, "client") << topic;
      EXPECT_FALSE(MayPublish(Role::kServer, topic)) << topic;
      EXPECT_TRUE(MaySubscribe(Role::kServer, topic)) << topic;
      EXPECT_TRUE(MayPublish(Role::kLearner, topic)) << topic;
      EXPECT_TRUE(MayPublish(Role::kPlanner, topic)) << topic;
    }
    // Every role finds servers.
    if (topic == kTopicServerStatus) {
      for (Role r : AllRoles()) EXPECT_TRUE(MaySubscribe(r, topic)) << RoleName(r);
    }
  }
  // The issue's examples: the evaluator writes nothing, a planner only
  // actions and controls and reads scans and states.
  for (const auto& [topic, writer] : topics) EXPECT_FALSE(MayPublish(Role::kEvaluator, topic));
  for (const auto& [topic, writer] : topics) {
    const bool act_or_ctrl =
        topic == kTopicAction || topic == kTopicActionBatch || topic == kTopicControl;
    EXPECT_EQ(MayPublish(Role::kPlanner, topic), act_or_ctrl) << topic;
  }
  for (const char* t : {kTopicObservation, kTopicObservationBatch, kTopicWorldState}) {
    EXPECT_TRUE(MaySubscribe(Role::kPlanner, t)) << t;
  }
  EXPECT_FALSE(MayPublish(Role::kScheduler, kTopicAction));
  EXPECT_TRUE(MayPublish(Role::kScheduler, kTopicControl));
}

TEST(SecurityTable, DocsPageShowsTheTable) {
  const std::string page = Read(std::string(NAVSAFE_SOURCE_DIR) + "/docs/security.md");
  const std::string begin = "<!-- roles: generated from RolePermissionTable() -->\n";
  const size_t b = page.find(begin);
  ASSERT_NE(b, std::string::npos) << "docs/security.md lost its role table marker";
  const size_t e = page.find("<!-- /roles -->", b);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(page.substr(b + begin.size(), e - b - begin.size()), RoleTableMarkdown())
      << "docs/security.md's role table differs from the code's; paste:\n"
      << RoleTableMarkdown();
}

// The <topic>s of one <publish> or <subscribe> block of a grant.
std::set<std::string> TopicsIn(const std::string& xml, const std::string& grant,
                               const std::string& tag) {
  std::set<std::string> out;
  const size_t g = xml.find("<grant name=\"navsafe_" + grant + "\">");
  if (g == std::string::npos) return {"<no grant>"};
  const size_t ge = xml.find("</grant>", g);
  const size_t b = xml.find("<" + tag + ">", g);
  if (b == std::string::npos || b > ge) return out;
  const size_t e = xml.find("</" + tag + ">", b);
  const std::regex topic(R"(<topic>([^<]+)</topic>)");
  const std::string block = xml.substr(b, e - b);
  for (std::sregex_iterator it(block.begin(), block.end(), topic), end; it != end; ++it) {
    out.insert((*it)[1]);
  }
  return out;
}

TEST(SecurityDocuments, PermissionsAreTheTable) {
  const std::string xml = PermissionsXml("2026-01-01T00:00:00", "2027-01-01T00:00:00");
  for (const RolePermissions& p : RolePermissionTable()) {
    const std::set<std::string> pub(p.publish.begin(), p.publish.end());
    const std::set<std::string> sub(p.subscribe.begin(), p.subscribe.end());
    EXPECT_EQ(TopicsIn(xml, RoleName(p.role), "publish"), pub) << RoleName(p.role);
    EXPECT_EQ(TopicsIn(xml, RoleName(p.role), "subscribe"), sub) << RoleName(p.role);
    EXPECT_NE(xml.find("<subject_name>" + SubjectOf(p.role) + "</subject_name>"),
              std::string::npos);
  }
  EXPECT_EQ(SubjectOf(Role::kPlanner), "CN=navsafe planner,OU=planner,O=navsafe");
  // Nothing is allowed that is not listed.
  EXPECT_EQ(std::count(xml.begin(), xml.end(), '<') > 0, true);
  size_t denies = 0;
  for (size_t at = 0; (at = xml.find("<default>DENY</default>", at)) != std::string::npos; ++at) {
    ++denies;
  }
  EXPECT_EQ(denies, AllRoles().size());
}

TEST(SecurityDocuments, GovernanceLetsNoUnauthenticatedPeerIn) {
  const std::string xml = GovernanceXml();
  EXPECT_NE(xml.find("<allow_unauthenticated_participants>false"), std::string::npos);
  EXPECT_NE(xml.find("<enable_join_access_control>true"), std::string::npos);
  for (const char* t : {kTopicAction, kTopicControl, kTopicObservation, kTopicServerStatus}) {
    EXPECT_NE(xml.find(std::string("<topic_expression>") + t + "</topic_expression>"),
              std::string::npos)
        << t;
  }
  EXPECT_EQ(xml.find("<enable_write_access_control>false"), std::string::npos);
  EXPECT_EQ(xml.find("<data_protection_kind>NONE"), std::string::npos);
}

struct SecDir {
  testing::TestDds t = testing::MakeTestDds("sec");
  std::string dir = t.dir + "/sec";
};

TEST(SecurityInit, WritesADirectoryEveryRoleAccepts) {
  SecDir d;
  ASSERT_TRUE(InitSecurityDir(d.dir, InitOptions{}).ok());
  for (Role r : AllRoles()) {
    const Status st = CheckSecurityFiles(d.dir, r);
    EXPECT_TRUE(st.ok()) << RoleName(r) << ": " << st.ToString();
    struct stat s {};
    ASSERT_EQ(::stat(FilesOf(d.dir, r).key.c_str(), &s), 0);
    EXPECT_EQ(s.st_mode & 0777, 0600u) << "private keys are the owner's only";
  }
  struct stat s {};
  ASSERT_EQ(::stat((d.dir + "/ca/key.pem").c_str(), &s), 0);
  EXPECT_EQ(s.st_mode & 0777, 0600u);
  for (const char* f : {"governance.xml", "permissions.xml", "governance.p7s", "permissions.p7s"}) {
    EXPECT_TRUE(fs::exists(d.dir + "/" + f)) << f;
  }
  // The signed permissions carry the generated XML.
  EXPECT_NE(Read(d.dir + "/permissions.p7s").find("navsafe_evaluator"), std::string::npos);
}

TEST(SecurityInit, RefusesAnExistingCaUnlessRotating) {
  SecDir d;
  ASSERT_TRUE(InitSecurityDir(d.dir, InitOptions{}).ok());
  const std::string ca = Read(d.dir + "/ca/cert.pem");
  const std::string learner = Read(d.dir + "/learner/cert.pem");
  const Status again = InitSecurityDir(d.dir, InitOptions{});
  EXPECT_FALSE(again.ok());
  EXPECT_NE(again.message().find("ca/cert.pem"), std::string::npos) << again.message();
  // --reuse-ca: the same CA, new identities.
  InitOptions reuse;
  reuse.reuse_ca = true;
  ASSERT_TRUE(InitSecurityDir(d.dir, reuse).ok());
  EXPECT_EQ(Read(d.dir + "/ca/cert.pem"), ca);
  EXPECT_NE(Read(d.dir + "/learner/cert.pem"), learner);
  // --force: a new CA.
  InitOptions force;
  force.force = true;
  ASSERT_TRUE(InitSecurityDir(d.dir, force).ok());
  EXPECT_NE(Read(d.dir + "/ca/cert.pem"), ca);
  EXPECT_TRUE(CheckSecurityFiles(d.dir, Role::kServer).ok());
}

TEST(SecurityInit, BadFilesAreRefusedWithTheirName) {
  SecDir d;
  ASSERT_TRUE(InitSecurityDir(d.dir, InitOptions{}).ok());
  const SecurityFiles f = FilesOf(d.dir, Role::kLearner);
  auto expect_error = [&](const std::string& file, const std::string& what) {
    const Status st = CheckSecurityFiles(d.dir, Role::kLearner);
    EXPECT_FALSE(st.ok()) << what;
    EXPECT_NE(st.message().find(file), std::string::npos) << what << ": " << st.message();
    // The participant factory gives the same error, and creates nothing.
    DdsOptions o;
    o.transport = Transport::kLoopback;
    o.security_dir = d.dir;
    o.security_role = Role::kLearner;
    fdds::DomainParticipant* p = nullptr;
    const Status cp = CreateParticipant(o, nullptr, fdds::StatusMask::none(), &p);
    EXPECT_FALSE(cp.ok()) << what;
    EXPECT_EQ(p, nullptr);
    EXPECT_NE(cp.message().find(file), std::string::npos) << cp.message();
  };
  const std::string key = Read(f.key), cert = Read(f.cert), perm = Read(f.permissions);
  fs::remove(f.key);
  expect_error(f.key, "missing key");
  Write(f.key, "not a key\n");
  expect_error(f.key, "garbage key");
  Write(f.key, Read(FilesOf(d.dir, Role::kPlanner).key));
  expect_error(f.key, "another identity's key");
  Write(f.key, key);
  Write(f.cert, Read(FilesOf(d.dir, Role::kPlanner).cert));
  Write(f.key, Read(FilesOf(d.dir, Role::kPlanner).key));
  expect_error(f.cert, "another role's certificate");
  Write(f.key, key);
  Write(f.cert, cert);
  // A certificate of another CA.
  SecDir other;
  ASSERT_TRUE(InitSecurityDir(other.dir, InitOptions{}).ok());
  Write(f.cert, Read(FilesOf(other.dir, Role::kLearner).cert));
  Write(f.key, Read(FilesOf(other.dir, Role::kLearner).key));
  expect_error(f.cert, "a foreign CA's certificate");
  Write(f.key, key);
  Write(f.cert, cert);
  // A permissions document edited after signing.
  std::string edited = perm;
  const size_t at = edited.find("navsafe/observation</topic>");
  ASSERT_NE(at, std::string::npos);
  edited.replace(at, 7, "navsafX");
  Write(f.permissions, edited);
  expect_error(f.permissions, "an edited permissions document");
  Write(f.permissions, perm);
  EXPECT_TRUE(CheckSecurityFiles(d.dir, Role::kLearner).ok());
  // A process that chose no role.
  EXPECT_FALSE(CheckSecurityFiles(d.dir, Role::kNone).ok());
}

TEST(SecurityEnvironment, NavsafeSecurityTurnsItOn) {
  ::setenv("NAVSAFE_SECURITY", "/some/dir", 1);
  ::setenv("NAVSAFE_SECURITY_ROLE", "planner", 1);
  DdsOptions o;
  EXPECT_TRUE(ApplyEnvironment(&o).ok());
  EXPECT_EQ(o.security_dir, "/some/dir");
  EXPECT_EQ(o.security_role, Role::kPlanner);
  DdsOptions chosen;
  chosen.security_role = Role::kServer;  // a process's own choice stays
  EXPECT_TRUE(ApplyEnvironment(&chosen).ok());
  EXPECT_EQ(chosen.security_role, Role::kServer);
  ::setenv("NAVSAFE_SECURITY_ROLE", "admin", 1);
  DdsOptions bad;
  const Status st = ApplyEnvironment(&bad);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("NAVSAFE_SECURITY_ROLE"), std::string::npos);
  ::unsetenv("NAVSAFE_SECURITY");
  ::unsetenv("NAVSAFE_SECURITY_ROLE");
}

msg::Control Ctl(msg::ControlCommand cmd, bool takeover = false, bool keep_owner = false) {
  msg::Control c;
  c.command(cmd);
  c.takeover(takeover);
  c.keep_owner(keep_owner);
  return c;
}

TEST(SecurityControl, EachRoleSendsOnlyItsCommands) {
  using R = Role;
  // The learner: everything.
  for (auto cmd : {msg::CONTROL_RESET, msg::CONTROL_PAUSE, msg::CONTROL_RESUME,
                   msg::CONTROL_SET_STAGE, msg::CONTROL_RELEASE}) {
    EXPECT_TRUE(AuthorizeControl(R::kLearner, Ctl(cmd, true)).ok());
  }
  // A planner: its own envs, no takeover, no curriculum.
  EXPECT_TRUE(AuthorizeControl(R::kPlanner, Ctl(msg::CONTROL_RESET)).ok());
  EXPECT_TRUE(AuthorizeControl(R::kPlanner, Ctl(msg::CONTROL_RELEASE)).ok());
  const Status take = AuthorizeControl(R::kPlanner, Ctl(msg::CONTROL_RESET, true));
  EXPECT_FALSE(take.ok());
  EXPECT_NE(take.message().find("role planner may not take over"), std::string::npos);
  EXPECT_FALSE(AuthorizeControl(R::kPlanner, Ctl(msg::CONTROL_SET_STAGE)).ok());
  // The scheduler: keep_owner resets only.
  EXPECT_TRUE(AuthorizeControl(R::kScheduler, Ctl(msg::CONTROL_RESET, false, true)).ok());
  EXPECT_FALSE(AuthorizeControl(R::kScheduler, Ctl(msg::CONTROL_RESET)).ok());
  EXPECT_FALSE(AuthorizeControl(R::kScheduler, Ctl(msg::CONTROL_RESET, true, true)).ok());
  EXPECT_FALSE(AuthorizeControl(R::kScheduler, Ctl(msg::CONTROL_SET_STAGE)).ok());
  // The evaluator, the server, an unknown identity: nothing.
  for (R r : {R::kEvaluator, R::kServer, R::kNone}) {
    EXPECT_FALSE(AuthorizeControl(r, Ctl(msg::CONTROL_RESET)).ok()) << RoleName(r);
  }
}

TEST(SecurityControl, PrefixHashesTellTheRolesApart) {
  std::set<std::array<uint8_t, 6>> seen;
  for (Role r : AllRoles()) {
    const auto h = PrefixHashOf(r);
    EXPECT_EQ(h[0] & 0x80, 0x80) << "PKI-DH sets the prefix's first bit";
    EXPECT_TRUE(seen.insert(h).second) << RoleName(r);
    std::array<uint8_t, 12> prefix{};
    std::copy(h.begin(), h.end(), prefix.begin());
    prefix[11] = 0x5a;  // the candidate GUID's part is free
    EXPECT_EQ(RoleOfPrefix(prefix), r);
  }
  // An unsecured participant's prefix (vendor id 01.0f first) is no role.
  std::array<uint8_t, 12> plain = {0x01, 0x0f, 0x12, 0x34, 0, 0, 0, 0, 0, 0, 0, 1};
  EXPECT_EQ(RoleOfPrefix(plain), Role::kNone);
}

}  // namespace
}  // namespace dds
}  // namespace navsafe
