// libFuzzer: the checkpoint reader (parse and every check it makes).
#include "fuzz_util.h"
#include "navsafe/agent/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = navsafe::fuzz::AsFile("policy.ckpt", data, size);
  navsafe::agent::pb::Checkpoint ckpt;
  (void)navsafe::agent::ReadCheckpointFile(path, &ckpt);
  return 0;
}
