// Helpers shared by the common/ tests: paths and inline configs.
#pragma once

#include <fstream>
#include <memory>
#include <string>

#include "navsafe/common/model.h"

namespace navsafe::testing {

inline std::string SourcePath(const std::string& rel) {
  return std::string(NAVSAFE_SOURCE_DIR) + "/" + rel;
}

inline std::string WriteTemp(const std::string& name, const std::string& content) {
  const std::string path = std::string(::testing::TempDir()) + name;
  std::ofstream(path) << content;
  return path;
}

inline std::shared_ptr<Model> LoadProfile(const std::string& name) {
  auto m = std::make_shared<Model>();
  Status st = LoadModel(SourcePath("configs/profiles/" + name + ".pbtxt"), m.get());
  if (!st.ok()) throw std::runtime_error(st.ToString());
  return m;
}

}  // namespace navsafe::testing
