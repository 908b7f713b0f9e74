// navsafe-server configuration: loading (text-format or JSON ServerConfig,
// server/proto/navsafe/server.proto), validation, and resolution of paths,
// environment overrides and the server id. Thread-safe (pure functions).
#pragma once

#include <string>

#include "navsafe/common/status.h"
#include "navsafe/idl/dds_setup.h"
#include "navsafe/server.pb.h"

namespace navsafe {
namespace server {

// A validated config with every path made absolute-or-cwd-relative, the
// environment applied and the server id decided.
struct ResolvedServerConfig {
  server_config::ServerConfig cfg;
  std::string env_config_path;  // EnvConfig file
  std::string scenario_dir;
  dds::DdsOptions dds;
  std::string server_id;
  bool explicit_id = false;
};

// Reads a .pbtxt/.txt (text format) or .json ServerConfig. Errors name the
// file and the parser's message (line:column).
Status LoadServerConfig(const std::string& path, server_config::ServerConfig* out);

// Validates `cfg` (errors name the field and value), resolves relative paths
// against `config_dir`, applies NAVSAFE_SERVER_ID and the DDS variables
// (dds::ApplyEnvironment) and derives the server id when none is set.
Status ResolveServerConfig(const server_config::ServerConfig& cfg, const std::string& config_dir,
                           ResolvedServerConfig* out);

// Directory part of a path ("." when none).
std::string DirName(const std::string& path);

}  // namespace server
}  // namespace navsafe
