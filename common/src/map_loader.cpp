// LoadRosMap: ROS map_server maps (YAML + PGM occupancy grid) as boxes.
//
// YAML: a small hand parser for the flat files map_server writes: one
// `key: value` per line, `#` comments, optional quotes around strings, lists
// in flow style `[a, b, c]` (or one `- item` per indented line). Required keys
// (as in ROS map_server): image, resolution, origin, negate, occupied_thresh,
// free_thresh; optional: mode (trinary | scale | raw, default trinary).
// Unknown keys are ignored.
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

std::string Unquote(const std::string& s) {
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front())
    return s.substr(1, s.size() - 2);
  return s;
}

// Cuts a `#` comment that is not inside quotes.
std::string StripComment(const std::string& line) {
  char quote = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#') {
      return line.substr(0, i);
    }
  }
  return line;
}

struct YamlValue {
  std::string text;
  int line = 0;
};

Status ParseYaml(const std::string& path, std::map<std::string, YamlValue>* out) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "map YAML", kMaxTextFileBytes, &text));
  std::istringstream in(text);
  std::string raw;
  int line_no = 0;
  std::string list_key;  // key whose value is a block list being collected
  std::vector<std::string> list_items;
  auto flush_list = [&]() {
    if (list_key.empty()) return;
    std::string v = "[";
    for (size_t i = 0; i < list_items.size(); ++i) v += (i ? ", " : "") + list_items[i];
    (*out)[list_key].text = v + "]";
    list_key.clear();
    list_items.clear();
  };
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string no_comment = StripComment(raw);
    const std::string line = Trim(no_comment);
    if (line.empty() || line == "---" || line == "...") continue;
    const bool indented = no_comment[0] == ' ' || no_comment[0] == '\t';
    if (indented) {
      // Block-list item of the previous key, or nested content of a key we
      // do not use.
      if (!list_key.empty() && line[0] == '-') list_items.push_back(Trim(line.substr(1)));
      continue;
    }
    flush_list();
    const size_t colon = line.find(':');
    if (colon == std::string::npos || colon == 0)
      return Status::InvalidArgument(path + ":" + std::to_string(line_no) +
                                     ": expected 'key: value', got '" + line + "'");
    const std::string key = Trim(line.substr(0, colon));
    const std::string value = Trim(line.substr(colon + 1));
    if (out->count(key))
      return Status::InvalidArgument(path + ":" + std::to_string(line_no) + ": duplicate key '" +
                                     key + "'");
    (*out)[key] = {value, line_no};
    if (value.empty()) list_key = key;
  }
  flush_list();
  return Status::Ok();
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
  m->image = Unquote(kv["image"].text);
  if (m->image.empty()) return Status::InvalidArgument(path + ": key 'image' is empty");

  NAVSAFE_RETURN_IF_ERROR(ParseDouble(path, "resolution", kv["resolution"].text, &m->resolution));
  if (!(m->resolution > 0.0))
    return Status::InvalidArgument(path + ": key 'resolution' must be > 0, got " +
                                   kv["resolution"].text);

  // origin: [x, y, yaw]
  std::string o = kv["origin"].text;
  if (o.size() < 2 || o.front() != '[' || o.back() != ']')
    return Status::InvalidArgument(path + ": key 'origin' must be a list [x, y, yaw], got '" + o +
                                   "'");
  std::vector<std::string> parts;
  std::stringstream ss(o.substr(1, o.size() - 2));
  std::string item;
  while (std::getline(ss, item, ',')) parts.push_back(item);
  if (parts.size() != 3)
    return Status::InvalidArgument(path + ": key 'origin' needs 3 numbers [x, y, yaw], got '" + o +
                                   "'");
  for (int i = 0; i < 3; ++i)
    NAVSAFE_RETURN_IF_ERROR(ParseDouble(path, "origin", parts[i], &m->origin[i]));

  const std::string neg = Unquote(kv["negate"].text);
  if (neg == "0" || neg == "false" || neg == "False") {
    m->negate = false;
  } else if (neg == "1" || neg == "true" || neg == "True") {
    m->negate = true;
  } else {
    return Status::InvalidArgument(path + ": key 'negate' must be 0 or 1, got '" + neg + "'");
  }

  NAVSAFE_RETURN_IF_ERROR(
      ParseDouble(path, "occupied_thresh", kv["occupied_thresh"].text, &m->occupied_thresh));
  NAVSAFE_RETURN_IF_ERROR(
      ParseDouble(path, "free_thresh", kv["free_thresh"].text, &m->free_thresh));
  if (m->occupied_thresh < 0.0 || m->occupied_thresh > 1.0)
    return Status::InvalidArgument(path + ": key 'occupied_thresh' must be in [0, 1], got " +
                                   kv["occupied_thresh"].text);
  if (m->free_thresh < 0.0 || m->free_thresh > 1.0)
    return Status::InvalidArgument(path + ": key 'free_thresh' must be in [0, 1], got " +
                                   kv["free_thresh"].text);

  if (kv.count("mode")) {
    const std::string mode = Unquote(kv["mode"].text);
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
