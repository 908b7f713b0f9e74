// libFuzzer: ROS maps. The input is split at the first "\n---\n": the YAML
// before it, the PGM image after it (the YAML's `image` should name
// map.pgm; without the separator the input is the image of a fixed YAML).
#include <cstring>

#include "fuzz_util.h"
#include "navsafe/common/static_world.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  const size_t cut = in.find("\n---\n");
  std::string yaml, pgm;
  if (cut == std::string::npos) {
    yaml =
        "image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
    pgm = in;
  } else {
    yaml = in.substr(0, cut);
    pgm = in.substr(cut + 5);
  }
  navsafe::fuzz::AsFile("map.pgm", reinterpret_cast<const uint8_t*>(pgm.data()), pgm.size());
  const std::string y =
      navsafe::fuzz::AsFile("map.yaml", reinterpret_cast<const uint8_t*>(yaml.data()), yaml.size());
  navsafe::StaticWorld w;
  (void)navsafe::LoadRosMap(y, &w);
  return 0;
}
