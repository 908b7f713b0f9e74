// LoadRosMap: ROS map_server maps (YAML + PGM occupancy grid) as boxes.
//
// YAML: read by yaml-cpp; the top level is a map of `key: value` pairs (a
// duplicate key is an error naming its line). Required keys (as in ROS
// map_server): image, resolution, origin (a list [x, y, yaw]), negate,
// occupied_thresh, free_thresh; optional: mode (trinary | scale | raw,
// default trinary). Unknown keys are ignored, whatever their value.
//
// Occupancy (ROS convention), pixel value v of maxval M:
//   trinary/scale: p = (M − v)/M, or v/M with negate; occupied when
//                  p > occupied_thresh;
//   raw:           p = v/100 for v ≤ 100 (larger values are unknown).
// Free and unknown cells are both free space for the simulator: only occupied
// cells become geometry. free_thresh is validated but otherwise unused.
//
// Geometry: row 0 of the image is the top (max y) of the map; cell (row, col)
// covers origin + R(yaw)·([col, col+1] × [h−1−row, h−row])·resolution.
// Occupied cells are merged greedily: runs along each row, then runs with
// identical column extent on consecutive rows into one rectangle. Each
// rectangle becomes a StaticWorld box (angle = yaw). The caller calls
// world->Build() afterwards. On any error nothing is added to the world.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "navsafe/common/file_io.h"
#include "navsafe/common/static_world.h"

namespace navsafe {
namespace {
// The largest PGM read (a 16k x 16k 16-bit image is 512 MiB).
constexpr size_t kMaxPgmBytes = size_t(1) << 30;
// Boxes (Box2D fixtures) one map may add to the static world.
constexpr size_t kMaxMapBoxes = 20000;

std::string Trim(const std::string& s) {
  const char* ws = " \t\r\n";
  const size_t b = s.find_first_not_of(ws);
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

// The top-level `key: value` pairs of the map YAML (yaml-cpp), each with its
// 1-based line. Duplicate keys are refused (yaml-cpp would keep the first).
struct YamlValue {
  YAML::Node node;
  int line = 0;
};

Status ParseYaml(const std::string& path, std::map<std::string, YamlValue>* out) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "map YAML", kMaxTextFileBytes, &text));
  // yaml-cpp folds a top-level line without a colon into the value above
  // it (the plain scalar goes on); in a map file that is a typo: refuse it
  // by line, as map_server's users expect.
  {
    std::istringstream in(text);
    std::string raw;
    for (int line_no = 1; std::getline(in, raw); ++line_no) {
      const std::string line = Trim(raw);
      if (line.empty() || raw[0] == ' ' || raw[0] == '\t' || line[0] == '#' || line[0] == '-' ||
          line == "..." || line[0] == '}' || line[0] == ']') {
        continue;
      }
      if (line.find(':') == std::string::npos) {
        return Status::InvalidArgument(path + ":" + std::to_string(line_no) +
                                       ": expected 'key: value', got '" + line + "'");
      }
    }
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(path + ":" + std::to_string(e.mark.line + 1) +
                                   ": expected 'key: value' lines (" + e.msg + ")");
  }
  if (root.IsNull()) return Status::Ok();  // empty: every key is missing
  if (!root.IsMap()) {
    return Status::InvalidArgument(path + ":" + std::to_string(root.Mark().line + 1) +
                                   ": expected 'key: value' lines, got a " +
                                   (root.IsSequence() ? "list" : "single value"));
  }
  for (auto it = root.begin(); it != root.end(); ++it) {
    const int line = it->first.Mark().line + 1;
    if (!it->first.IsScalar()) {
      return Status::InvalidArgument(path + ":" + std::to_string(line) +
                                     ": expected 'key: value', got a non-scalar key");
    }
    const std::string key = it->first.Scalar();
    if (out->count(key)) {
      return Status::InvalidArgument(path + ":" + std::to_string(line) + ": duplicate key '" + key +
                                     "'");
    }
    (*out)[key] = {it->second, line};
  }
  return Status::Ok();
}

// The text of a scalar value ("" for null); false for a list or a map.
bool ScalarText(const YAML::Node& n, std::string* text) {
  if (n.IsNull()) {
    text->clear();
    return true;
  }
  if (!n.IsScalar()) return false;
  *text = n.Scalar();
  return true;
}

// How a value reads back in a message: the scalar, or a flow-style list.
std::string Show(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  if (n.IsNull()) return "";
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

Status ParseDouble(const std::string& path, const std::string& key, const std::string& text,
                   double* v) {
  const std::string t = Trim(text);
  if (t.empty()) return Status::InvalidArgument(path + ": key '" + key + "' has no value");
  errno = 0;
  char* end = nullptr;
  const double x = std::strtod(t.c_str(), &end);
  if (end == t.c_str() || *end != '\0' || errno == ERANGE)
    return Status::InvalidArgument(path + ": key '" + key + "': bad number '" + t + "'");
  if (!std::isfinite(x))
    return Status::InvalidArgument(path + ": key '" + key + "': value '" + t + "' is not finite");
  *v = x;
  return Status::Ok();
}

// A scalar key read as a number (the same messages as ParseDouble).
Status NumberOf(const std::string& path, const std::string& key, const YAML::Node& n, double* v) {
  std::string text;
  if (!ScalarText(n, &text)) {
    return Status::InvalidArgument(path + ": key '" + key + "': bad number '" + Show(n) + "'");
  }
  return ParseDouble(path, key, text, v);
}

struct MapMeta {
  std::string image;
  double resolution = 0.0;
  double origin[3] = {0.0, 0.0, 0.0};
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  enum Mode { kTrinary, kScale, kRaw } mode = kTrinary;
};

Status ParseMeta(const std::string& path, MapMeta* m) {
  std::map<std::string, YamlValue> kv;
  NAVSAFE_RETURN_IF_ERROR(ParseYaml(path, &kv));
  for (const char* key :
       {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}) {
    if (!kv.count(key)) return Status::InvalidArgument(path + ": missing key '" + key + "'");
  }
  if (!ScalarText(kv["image"].node, &m->image)) {
    return Status::InvalidArgument(path + ": key 'image' must be a file name, got '" +
                                   Show(kv["image"].node) + "'");
  }
  if (m->image.empty()) return Status::InvalidArgument(path + ": key 'image' is empty");

  NAVSAFE_RETURN_IF_ERROR(NumberOf(path, "resolution", kv["resolution"].node, &m->resolution));
  if (!(m->resolution > 0.0))
    return Status::InvalidArgument(path + ": key 'resolution' must be > 0, got " +
                                   Show(kv["resolution"].node));

  // origin: [x, y, yaw]
  const YAML::Node& o = kv["origin"].node;
  if (!o.IsSequence())
    return Status::InvalidArgument(path + ": key 'origin' must be a list [x, y, yaw], got '" +
                                   Show(o) + "'");
  if (o.size() != 3)
    return Status::InvalidArgument(path + ": key 'origin' needs 3 numbers [x, y, yaw], got '" +
                                   Show(o) + "'");
  for (size_t i = 0; i < 3; ++i)
    NAVSAFE_RETURN_IF_ERROR(NumberOf(path, "origin", o[i], &m->origin[i]));

  std::string neg;
  ScalarText(kv["negate"].node, &neg);
  if (neg == "0" || neg == "false" || neg == "False") {
    m->negate = false;
  } else if (neg == "1" || neg == "true" || neg == "True") {
    m->negate = true;
  } else {
    return Status::InvalidArgument(path + ": key 'negate' must be 0 or 1, got '" +
                                   Show(kv["negate"].node) + "'");
  }

  NAVSAFE_RETURN_IF_ERROR(
      NumberOf(path, "occupied_thresh", kv["occupied_thresh"].node, &m->occupied_thresh));
  NAVSAFE_RETURN_IF_ERROR(NumberOf(path, "free_thresh", kv["free_thresh"].node, &m->free_thresh));
  if (m->occupied_thresh < 0.0 || m->occupied_thresh > 1.0)
    return Status::InvalidArgument(path + ": key 'occupied_thresh' must be in [0, 1], got " +
                                   Show(kv["occupied_thresh"].node));
  if (m->free_thresh < 0.0 || m->free_thresh > 1.0)
    return Status::InvalidArgument(path + ": key 'free_thresh' must be in [0, 1], got " +
                                   Show(kv["free_thresh"].node));

  if (kv.count("mode")) {
    std::string mode;
    ScalarText(kv["mode"].node, &mode);
    if (mode == "trinary") {
      m->mode = MapMeta::kTrinary;
    } else if (mode == "scale") {
      m->mode = MapMeta::kScale;
    } else if (mode == "raw") {
      m->mode = MapMeta::kRaw;
    } else {
      return Status::InvalidArgument(path + ": key 'mode' must be trinary, scale or raw, got '" +
                                     mode + "'");
    }
  }
  return Status::Ok();
}

struct Pgm {
  int width = 0, height = 0, maxval = 0;
  std::vector<uint8_t> pixels;  // row-major, row 0 = top
};

// Reads whitespace-separated header tokens, skipping `#` comments.
class PgmReader {
 public:
  explicit PgmReader(const std::string& data) : d_(data) {}
  void SkipSpaceAndComments() {
    while (pos_ < d_.size()) {
      const char c = d_[pos_];
      if (c == '#') {
        while (pos_ < d_.size() && d_[pos_] != '\n' && d_[pos_] != '\r') ++pos_;
      } else if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f') {
        ++pos_;
      } else {
        break;
      }
    }
  }
  // Unsigned decimal integer (at most 9 digits); false when none is there.
  bool ReadUint(long* v) {
    SkipSpaceAndComments();
    size_t digits = 0;
    long x = 0;
    while (pos_ < d_.size() && d_[pos_] >= '0' && d_[pos_] <= '9') {
      if (++digits > 9) return false;
      x = x * 10 + (d_[pos_] - '0');
      ++pos_;
    }
    if (digits == 0) return false;
    *v = x;
    return true;
  }
  size_t pos() const { return pos_; }
  void set_pos(size_t p) { pos_ = p; }
  bool AtEnd() const { return pos_ >= d_.size(); }
  char Peek() const { return d_[pos_]; }

 private:
  const std::string& d_;
  size_t pos_ = 0;
};

Status ReadPgm(const std::string& path, Pgm* pgm) {
  std::string data;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "PGM image", kMaxPgmBytes, &data));
  if (data.size() < 2 || data[0] != 'P' || (data[1] != '5' && data[1] != '2')) {
    std::string magic = data.substr(0, std::min<size_t>(2, data.size()));
    for (char& c : magic)
      if (c < 32 || c > 126) c = '?';
    return Status::Corrupt(path + ": bad magic '" + magic + "' (want P5 or P2 PGM)");
  }
  const bool binary = data[1] == '5';
  PgmReader r(data);
  r.set_pos(2);
  if (!r.AtEnd() && !std::isspace(static_cast<unsigned char>(r.Peek())) && r.Peek() != '#')
    return Status::Corrupt(path + ": bad magic (want P5 or P2 PGM)");
  long w = 0, h = 0, maxval = 0;
  if (!r.ReadUint(&w) || !r.ReadUint(&h) || !r.ReadUint(&maxval))
    return Status::Corrupt(path + ": truncated or malformed PGM header (width height maxval)");
  if (w == 0 || h == 0)
    return Status::Corrupt(path + ": zero image size " + std::to_string(w) + "x" +
                           std::to_string(h));
  if (w * h > (1L << 28))
    return Status::Corrupt(path + ": image too large " + std::to_string(w) + "x" +
                           std::to_string(h));
  if (maxval == 0 || maxval > 255)
    return Status::Corrupt(path + ": maxval " + std::to_string(maxval) +
                           " not supported (must be 1..255)");
  pgm->width = static_cast<int>(w);
  pgm->height = static_cast<int>(h);
  pgm->maxval = static_cast<int>(maxval);
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  pgm->pixels.resize(n);
  if (binary) {
    // Exactly one whitespace byte separates maxval from the raster.
    size_t p = r.pos();
    if (p >= data.size() || !std::isspace(static_cast<unsigned char>(data[p])))
      return Status::Corrupt(path + ": truncated PGM: no pixel data after the header");
    ++p;
    if (data.size() - p < n)
      return Status::Corrupt(path + ": truncated PGM: " + std::to_string(data.size() - p) + " of " +
                             std::to_string(n) + " pixel bytes (" + std::to_string(w) + "x" +
                             std::to_string(h) + ")");
    for (size_t i = 0; i < n; ++i) {
      const uint8_t v = static_cast<uint8_t>(data[p + i]);
      if (v > maxval)
        return Status::Corrupt(path + ": pixel " + std::to_string(i) + " value " +
                               std::to_string(v) + " > maxval " + std::to_string(maxval));
      pgm->pixels[i] = v;
    }
  } else {
    for (size_t i = 0; i < n; ++i) {
      long v = 0;
      if (!r.ReadUint(&v))
        return Status::Corrupt(path + ": truncated PGM: " + std::to_string(i) + " of " +
                               std::to_string(n) + " pixel values");
      if (v > maxval)
        return Status::Corrupt(path + ": pixel " + std::to_string(i) + " value " +
                               std::to_string(v) + " > maxval " + std::to_string(maxval));
      pgm->pixels[i] = static_cast<uint8_t>(v);
    }
  }
  return Status::Ok();
}

std::string ResolveImagePath(const std::string& yaml_path, const std::string& image) {
  if (!image.empty() && image[0] == '/') return image;
  const size_t slash = yaml_path.find_last_of('/');
  if (slash == std::string::npos) return image;
  return yaml_path.substr(0, slash + 1) + image;
}

struct Rect {
  int c0, c1;  // columns [c0, c1)
  int r0, r1;  // rows [r0, r1] (inclusive)
};

// Greedy merge: row runs, then equal-extent runs on consecutive rows.
// false (and *out partial) once more than `max_rects` rectangles come.
bool MergeCells(const std::vector<uint8_t>& occ, int w, int h, size_t max_rects,
                std::vector<Rect>* out) {
  std::vector<Rect>& done = *out;
  std::vector<Rect> active, next;
  for (int r = 0; r < h; ++r) {
    if (done.size() + active.size() > max_rects) return false;
    next.clear();
    size_t ai = 0;  // active rects are sorted by c0 and disjoint
    const uint8_t* row = &occ[static_cast<size_t>(r) * w];
    for (int c = 0; c < w;) {
      if (!row[c]) {
        ++c;
        continue;
      }
      const int c0 = c;
      while (c < w && row[c]) ++c;
      const int c1 = c;
      while (ai < active.size() && active[ai].c0 < c0) done.push_back(active[ai++]);
      if (ai < active.size() && active[ai].c0 == c0 && active[ai].c1 == c1) {
        Rect e = active[ai++];
        e.r1 = r;
        next.push_back(e);
      } else {
        next.push_back({c0, c1, r, r});
      }
    }
    while (ai < active.size()) done.push_back(active[ai++]);
    active.swap(next);
  }
  done.insert(done.end(), active.begin(), active.end());
  return done.size() <= max_rects;
}

}  // namespace

Status LoadRosMap(const std::string& yaml_path, StaticWorld* world) {
  if (world == nullptr) return Status::InvalidArgument("LoadRosMap: world is null");
  MapMeta meta;
  NAVSAFE_RETURN_IF_ERROR(ParseMeta(yaml_path, &meta));
  const std::string image_path = ResolveImagePath(yaml_path, meta.image);
  Pgm pgm;
  const Status st = ReadPgm(image_path, &pgm);
  if (!st.ok()) {
    // Name the YAML too: the image path alone may not say which map.
    const std::string msg = yaml_path + ": image: " + st.message();
    return st.code() == Status::kNotFound ? Status::NotFound(msg) : Status::Corrupt(msg);
  }

  // Occupancy per the ROS convention.
  const int w = pgm.width, h = pgm.height;
  std::vector<uint8_t> occ(pgm.pixels.size());
  const double M = pgm.maxval;
  for (size_t i = 0; i < occ.size(); ++i) {
    const double v = pgm.pixels[i];
    double p;
    if (meta.mode == MapMeta::kRaw) {
      p = v <= 100.0 ? v / 100.0 : -1.0;
    } else {
      p = meta.negate ? v / M : (M - v) / M;
    }
    occ[i] = p > meta.occupied_thresh ? 1 : 0;
  }

  // Each rectangle becomes a Box2D fixture: a map that merges into more
  // (a checkerboard) is refused before it exhausts memory.
  std::vector<Rect> rects;
  if (!MergeCells(occ, w, h, kMaxMapBoxes, &rects)) {
    return Status::InvalidArgument(
        yaml_path + ": the occupied cells merge into more than " + std::to_string(kMaxMapBoxes) +
        " boxes (a checkerboard-like map); the simulator takes at most that many: coarsen the "
        "map's resolution or simplify it");
  }
  const double res = meta.resolution, yaw = meta.origin[2];
  const double cs = std::cos(yaw), sn = std::sin(yaw);
  for (const Rect& rc : rects) {
    // Map-frame extent [m]: x in [c0, c1], y in [h−1−r1, h−r0] (cells).
    const double lx = 0.5 * (rc.c0 + rc.c1) * res;
    const double ly = 0.5 * ((h - 1 - rc.r1) + (h - rc.r0)) * res;
    BoxShape b;
    b.center = Vec2(meta.origin[0] + cs * lx - sn * ly, meta.origin[1] + sn * lx + cs * ly);
    b.half_x = 0.5 * (rc.c1 - rc.c0) * res;
    b.half_y = 0.5 * (rc.r1 - rc.r0 + 1) * res;
    b.angle_rad = yaw;
    world->AddBox(b);
  }
  return Status::Ok();
}

}  // namespace navsafe
