// Helpers shared by the common/ tests: paths and inline configs.
#pragma once

#include <unistd.h>

#include <fstream>
#include <memory>
#include <string>

#include "navsafe/common/model.h"

namespace navsafe::testing {

inline std::string SourcePath(const std::string& rel) {
  return std::string(NAVSAFE_SOURCE_DIR) + "/" + rel;
}

// Writes `content` to a file unique to this process and test (ctest runs
// test cases as parallel processes).
inline std::string WriteTemp(const std::string& name, const std::string& content) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string tag = info ? std::string(info->test_suite_name()) + "." + info->name() : "x";
  for (char& c : tag) {
    if (c == '/') c = '_';
  }
  const std::string path = std::string(::testing::TempDir()) + "navsafe_" +
                           std::to_string(::getpid()) + "_" + tag + "_" + name;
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
