// libFuzzer: .navrec streams (both versions) through the common reader and
// the evaluator's replay of them.
#include "fuzz_util.h"
#include "navsafe/common/record.h"
#include "navsafe/evaluator/record_replay.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = navsafe::fuzz::AsFile("rec.navrec", data, size);
  std::vector<navsafe::EpisodeRecord> eps;
  bool truncated = false;
  (void)navsafe::ReadRecords(path, &eps, &truncated);
  navsafe::eval::ReplayOptions opt;
  std::vector<navsafe::eval::EpisodeResult> out;
  navsafe::eval::ReplayStats st;
  (void)navsafe::eval::ReplayRecordFile(path, opt, &out, &st);
  return 0;
}
