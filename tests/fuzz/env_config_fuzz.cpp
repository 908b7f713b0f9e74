// libFuzzer: the EnvConfig loader and validator (text format, and JSON by
// the first byte) and, when it loads, the model built from it.
#include "fuzz_util.h"
#include "navsafe/common/model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const bool json = size > 0 && data[0] == '{';
  const std::string path = navsafe::fuzz::AsFile(json ? "cfg.json" : "cfg.pbtxt", data, size);
  navsafe::config::EnvConfig cfg;
  if (navsafe::LoadEnvConfig(path, &cfg).ok()) {
    navsafe::Model m;
    (void)navsafe::LoadModel(path, &m);
  }
  return 0;
}
