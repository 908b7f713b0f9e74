// libFuzzer: the evaluator's JSON parser and its persisted-episode lines.
#include "fuzz_util.h"
#include "navsafe/evaluator/json.h"
#include "navsafe/evaluator/results_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  navsafe::eval::JsonValue v;
  (void)navsafe::eval::ParseJson(text, &v);
  const std::string path = navsafe::fuzz::AsFile("episodes.jsonl", data, size);
  std::vector<navsafe::eval::EpisodeResult> lines;
  int64_t bad = 0;
  (void)navsafe::eval::LoadEpisodeLines(path, &lines, &bad);
  return 0;
}
