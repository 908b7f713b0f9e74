// libFuzzer: scenario files against the paper profile.
#include <memory>

#include "fuzz_util.h"
#include "navsafe/common/model.h"
#include "navsafe/common/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static std::shared_ptr<navsafe::Model> model = [] {
    auto m = std::make_shared<navsafe::Model>();
    if (!navsafe::LoadModel(NAVSAFE_SOURCE_DIR "/configs/profiles/paper.pbtxt", m.get()).ok())
      std::abort();
    return m;
  }();
  const bool json = size > 0 && data[0] == '{';
  const std::string path =
      navsafe::fuzz::AsFile(json ? "scenario.json" : "scenario.pbtxt", data, size);
  navsafe::Scenario s;
  (void)navsafe::LoadScenarioFile(*model, path, &s);
  return 0;
}
