// The configs the image ships in /opt/navsafe/configs/docker/ (docker/configs/
// in the repository) load and validate with the real loaders, with their
// relative paths resolved as in the image: configs/docker/ beside
// configs/profiles/, configs/scenarios/, ... (docker/stage.sh's layout).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "navsafe/agent/agent_config.h"
#include "navsafe/common/model.h"
#include "navsafe/server/server_config.h"

namespace fs = std::filesystem;

namespace {

const fs::path kRepo = NAVSAFE_SOURCE_DIR;

// A temporary copy of the image's configs/ layout, made of symlinks.
class ImageLayout {
 public:
  ImageLayout() {
    root_ = fs::temp_directory_path() /
            ("navsafe_docker_configs_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "configs");
    for (const auto& e : fs::directory_iterator(kRepo / "configs")) {
      fs::create_directory_symlink(e.path(), root_ / "configs" / e.path().filename());
    }
    // A real directory (as in the image): "docker/../profiles" must stay in
    // the layout, which a symlinked directory would leave.
    fs::create_directory(root_ / "configs" / "docker");
    for (const auto& e : fs::directory_iterator(kRepo / "docker" / "configs")) {
      fs::create_symlink(e.path(), root_ / "configs" / "docker" / e.path().filename());
    }
  }
  ~ImageLayout() {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
  fs::path docker_dir() const { return root_ / "configs" / "docker"; }
  fs::path root() const { return root_; }

 private:
  fs::path root_;
};

std::vector<fs::path> Matching(const std::string& prefix) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(kRepo / "docker" / "configs")) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0 && e.path().extension() == ".pbtxt") out.push_back(e.path());
  }
  return out;
}

TEST(DockerConfigs, ServerConfigsLoadAndResolveInTheImageLayout) {
  ImageLayout img;
  const std::vector<fs::path> files = Matching("server-");
  ASSERT_GE(files.size(), 2u) << "server-train, server-planner expected";
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const fs::path in_image = img.docker_dir() / f.filename();
    navsafe::server_config::ServerConfig cfg;
    navsafe::Status st = navsafe::server::LoadServerConfig(in_image.string(), &cfg);
    ASSERT_TRUE(st.ok()) << st.ToString();
    navsafe::server::ResolvedServerConfig r;
    st = navsafe::server::ResolveServerConfig(cfg, img.docker_dir().string(), &r);
    ASSERT_TRUE(st.ok()) << st.ToString();
    navsafe::config::EnvConfig env;
    st = navsafe::LoadEnvConfig(r.env_config_path, &env);
    EXPECT_TRUE(st.ok()) << r.env_config_path << ": " << st.ToString();
    EXPECT_TRUE(fs::is_directory(r.scenario_dir)) << r.scenario_dir;
    // The containers' transport comes from the environment, never the file:
    // the same file must work on one host and across containers.
    EXPECT_FALSE(cfg.has_dds()) << "DDS settings belong in NAVSAFE_* variables";
  }
}

// The demo runs configs/server/evaluation.pbtxt, the planner swap its own
// one-env variant: both must leave the episodes to the evaluator.
// Evaluation servers play the evaluation stream's benchmark set and reset
// from it by themselves (the evaluator counts; its resets would take the
// env away from the planner).
TEST(DockerConfigs, DemoAndPlannerServersPlayTheEvaluationBenchmarkStream) {
  ImageLayout img;
  for (const fs::path& path : {img.root() / "configs" / "server" / "evaluation.pbtxt",
                               img.docker_dir() / "server-planner.pbtxt"}) {
    SCOPED_TRACE(path.string());
    navsafe::server_config::ServerConfig cfg;
    ASSERT_TRUE(navsafe::server::LoadServerConfig(path.string(), &cfg).ok());
    EXPECT_EQ(cfg.mode(), navsafe::server_config::MODE_LOCKSTEP);
    EXPECT_TRUE(cfg.auto_reset());
    EXPECT_TRUE(cfg.evaluation_stream());
    EXPECT_TRUE(cfg.stream_benchmark());
  }
  navsafe::server_config::ServerConfig train;
  ASSERT_TRUE(
      navsafe::server::LoadServerConfig((img.docker_dir() / "server-train.pbtxt").string(), &train)
          .ok());
  // The learner starts every training episode itself (its own seeds).
  EXPECT_FALSE(train.auto_reset());
  EXPECT_FALSE(train.evaluation_stream());
}

TEST(DockerConfigs, AgentConfigsValidate) {
  const std::vector<fs::path> files = Matching("agent-");
  ASSERT_FALSE(files.empty());
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    navsafe::agent::pb::AgentConfig cfg;
    navsafe::Status st = navsafe::agent::LoadAgentConfig(f.string(), &cfg);
    ASSERT_TRUE(st.ok()) << st.ToString();
    st = navsafe::agent::ValidateAgentConfig(cfg, f.string());
    EXPECT_TRUE(st.ok()) << st.ToString();
  }
}

// The checks above can fail: a server config with a bad value is rejected
// by the same calls.
TEST(DockerConfigs, ABrokenServerConfigIsRejected) {
  ImageLayout img;
  const fs::path bad = img.root() / "bad.pbtxt";
  {
    std::ofstream o(bad);
    o << "env_config: \"configs/profiles/table1.pbtxt\"\nnum_envs: 0\n";
  }
  navsafe::server_config::ServerConfig cfg;
  navsafe::Status st = navsafe::server::LoadServerConfig(bad.string(), &cfg);
  if (st.ok()) {
    navsafe::server::ResolvedServerConfig r;
    st = navsafe::server::ResolveServerConfig(cfg, img.root().string(), &r);
  }
  EXPECT_FALSE(st.ok());
}

}  // namespace
