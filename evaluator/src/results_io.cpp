#include "navsafe/evaluator/results_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "navsafe/common/file_io.h"

namespace navsafe {
namespace eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kResultFormat = "navsafe-eval-result/1";

std::string Fmt(double v, int decimals) {
  if (!std::isfinite(v)) return "–";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}
// CSV cells are for people and spreadsheets: 10 significant digits.
std::string CsvNum(double v) {
  if (!std::isfinite(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}
std::string CsvStr(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) {
    if (c == '"')
      o += "\"\"";
    else
      o.push_back(c);
  }
  return o + "\"";
}

std::string EstJson(const Estimate& e) {
  return "{\"value\": " + JsonNumber(e.value) + ", \"lo\": " + JsonNumber(e.lo) +
         ", \"hi\": " + JsonNumber(e.hi) + ", \"n\": " + std::to_string(e.n) + "}";
}
Estimate EstFrom(const JsonValue* j) {
  Estimate e;
  e.value = e.lo = e.hi = kNaN;
  if (!j || !j->is_object()) return e;
  e.value = j->NumberOr("value", kNaN);
  e.lo = j->NumberOr("lo", kNaN);
  e.hi = j->NumberOr("hi", kNaN);
  e.n = int64_t(j->NumberOr("n", 0));
  return e;
}
int64_t IntOr(const JsonValue& j, const std::string& k, int64_t def) {
  const JsonValue* v = j.Find(k);
  return v && v->is_number() && std::isfinite(v->number()) ? int64_t(v->number()) : def;
}
// uint64 fields (seeds) travel as decimal strings: doubles lose bits.
uint64_t U64Or(const JsonValue& j, const std::string& k, uint64_t def) {
  const JsonValue* v = j.Find(k);
  if (!v) return def;
  if (v->is_string()) {
    char* end = nullptr;
    const unsigned long long x = std::strtoull(v->str().c_str(), &end, 10);
    return end && *end == '\0' && !v->str().empty() ? uint64_t(x) : def;
  }
  if (v->is_number() && v->number() >= 0) return uint64_t(v->number());
  return def;
}
std::string U64(uint64_t v) { return "\"" + std::to_string(v) + "\""; }

// The (percent) value of an estimate for the tables.
std::string Pct(const Estimate& e) { return Fmt(100.0 * e.value, 2); }
std::string PctCi(const Estimate& e) {
  if (e.n == 0) return "–";
  return Fmt(100.0 * e.value, 2) + " [" + Fmt(100.0 * e.lo, 1) + ", " + Fmt(100.0 * e.hi, 1) + "]";
}
std::string MeanCi(const Estimate& e, int dec) {
  if (e.n == 0) return "–";
  return Fmt(e.value, dec) + " [" + Fmt(e.lo, dec) + ", " + Fmt(e.hi, dec) + "]";
}
double ClassValue(const AggregateResult& a, const std::string& name, bool dist) {
  const int i = a.ClassIndex(name);
  if (i < 0 || a.classes[size_t(i)].episodes_present == 0) return kNaN;
  return dist ? a.classes[size_t(i)].min_dist_m.value : a.classes[size_t(i)].zone_own_s.value;
}
}  // namespace

const std::vector<PaperRow>& PaperTableOne() {
  static const std::vector<PaperRow> rows = {
      {"raw DRL (paper)",
       "raw",
       17.45,
       14.84,
       26.25,
       70.75,
       {1.49, 1.58, 1.53},
       1.53,
       {1.01, 1.85, 3.07},
       1.98},
      {"SZDRL (paper)",
       "sz",
       19.08,
       16.32,
       8.25,
       88.0,
       {1.70, 1.87, 2.01},
       1.86,
       {0.50, 0.92, 1.13},
       0.85},
      {"DZDRL (paper)",
       "dz",
       22.31,
       17.64,
       6.25,
       93.75,
       {1.66, 1.88, 1.97},
       1.84,
       {0.83, 1.50, 1.54},
       1.29},
  };
  return rows;
}

std::string EpisodesCsv(const std::vector<EpisodeResult>& episodes) {
  std::vector<std::string> names;
  std::map<std::string, size_t> idx;
  for (const EpisodeResult& r : episodes)
    for (const std::string& n : r.class_names)
      if (!idx.count(n)) {
        idx[n] = names.size();
        names.push_back(n);
      }
  std::ostringstream o;
  o << "server,env,episode,seed,scenario,outcome,complete,incomplete_reason,steps,time_s,"
       "path_length_m,server_path_length_m,start_goal_m,samples,duplicates,malformed,gaps,"
       "contact_steps,first_contact_step,disagreement,server_contact_mismatches,zone_flag_"
       "mismatches,"
       "collision_with,collision_class,robot_closing_mps,human_closing_mps,"
       "robot_speed_at_collision_mps,pedestrian_driven";
  for (const std::string& n : names)
    o << "," << n << "_count," << n << "_min_dist_m," << n << "_start_dist_m," << n
      << "_end_dist_m," << n << "_human_steps_static_s," << n << "_human_steps_dynamic_s," << n
      << "_any_steps_static_s," << n << "_any_steps_dynamic_s," << n << "_closer";
  o << "\n";
  for (const EpisodeResult& r : episodes) {
    o << CsvStr(r.key.server) << "," << r.key.env << "," << r.key.episode << "," << r.seed << ","
      << CsvStr(r.scenario) << "," << OutcomeLabel(r.outcome) << "," << (r.complete ? 1 : 0) << ","
      << CsvStr(r.incomplete_reason) << "," << r.steps << "," << CsvNum(r.time_s) << ","
      << CsvNum(r.path_length_m) << "," << CsvNum(r.server_path_length_m) << ","
      << CsvNum(r.start_goal_m) << "," << r.samples << "," << r.duplicates << "," << r.malformed
      << "," << r.gaps << "," << r.contact_steps << "," << r.first_contact_step << ","
      << DisagreementName(r.disagreement) << "," << r.server_contact_mismatches << ","
      << r.zone_flag_mismatches;
    const CollisionAttribution& ca = r.collision;
    const bool human = ca.with == CollisionObject::kHuman;
    o << "," << (ca.with == CollisionObject::kNone ? "" : CollisionObjectName(ca.with)) << ","
      << CsvStr(r.CollisionClassName()) << "," << CsvNum(ca.robot_closing_mps) << ","
      << CsvNum(ca.human_closing_mps) << "," << CsvNum(ca.robot_speed_mps) << ","
      << (human ? (ca.pedestrian_driven() ? "1" : "0") : "");
    for (const std::string& n : names) {
      int c = -1;
      for (size_t k = 0; k < r.class_names.size(); ++k)
        if (r.class_names[k] == n) c = int(k);
      if (c < 0 || size_t(c) >= r.classes.size() || !r.classes[size_t(c)].present) {
        o << ",0,,,,,,,,";
        continue;
      }
      const ClassEpisodeStats& cs = r.classes[size_t(c)];
      o << "," << cs.count << "," << CsvNum(cs.min_dist_m) << "," << CsvNum(cs.start_dist_m) << ","
        << CsvNum(cs.end_dist_m) << "," << CsvNum(r.ZoneSeconds(cs.human_steps_static)) << ","
        << CsvNum(r.ZoneSeconds(cs.human_steps_dynamic)) << ","
        << CsvNum(r.ZoneSeconds(cs.any_steps_static)) << ","
        << CsvNum(r.ZoneSeconds(cs.any_steps_dynamic)) << "," << (cs.closer_than_threshold ? 1 : 0);
    }
    o << "\n";
  }
  return o.str();
}

std::string AggregateJson(const AggregateResult& a) {
  std::ostringstream o;
  const AggregateConfig& c = a.config;
  o << "{\n  \"format\": " << JsonString(kResultFormat) << ",\n";
  o << "  \"label\": " << JsonString(c.label) << ",\n";
  o << "  \"variant\": " << JsonString(c.variant) << ",\n";
  o << "  \"profile\": " << JsonString(c.profile) << ",\n";
  o << "  \"set\": " << JsonString(c.set_name) << ",\n";
  o << "  \"own_zone\": " << JsonString(ZoneKindName(a.own_zone)) << ",\n";
  o << "  \"closer_threshold_m\": " << JsonNumber(c.closer_threshold_m) << ",\n";
  o << "  \"mean_interval\": "
    << JsonString(c.mean_interval == MeanInterval::kBootstrap ? "bootstrap" : "student_t") << ",\n";
  o << "  \"time_note\": "
    << JsonString("sim seconds (steps x dt); the authors logged steps x 0.11 s") << ",\n";
  o << "  \"episodes\": " << a.episodes << ",\n  \"complete\": " << a.complete
    << ",\n  \"incomplete\": " << a.incomplete << ",\n";
  o << "  \"counts\": {\"success\": " << a.success << ", \"collision\": " << a.collision
    << ", \"timeout\": " << a.timeout << ", \"error\": " << a.error << "},\n";
  o << "  \"success_rate\": " << EstJson(a.success_rate) << ",\n";
  o << "  \"collision_rate\": " << EstJson(a.collision_rate) << ",\n";
  o << "  \"timeout_rate\": " << EstJson(a.timeout_rate) << ",\n";
  o << "  \"time_to_goal_s\": " << EstJson(a.time_to_goal_s) << ",\n";
  o << "  \"steps_to_goal\": " << EstJson(a.steps_to_goal) << ",\n";
  o << "  \"path_length_m\": " << EstJson(a.path_length_m) << ",\n";
  o << "  \"path_efficiency\": " << EstJson(a.path_efficiency) << ",\n";
  o << "  \"spl\": " << EstJson(a.spl) << ",\n";
  o << "  \"classes\": [";
  for (size_t k = 0; k < a.classes.size(); ++k) {
    const ClassAggregate& ca = a.classes[k];
    o << (k ? "," : "") << "\n    {\"name\": " << JsonString(ca.name)
      << ", \"episodes_present\": " << ca.episodes_present
      << ",\n     \"min_dist_m\": " << EstJson(ca.min_dist_m)
      << ",\n     \"zone_own_s\": " << EstJson(ca.zone_own_s)
      << ",\n     \"zone_human_steps_static_s\": " << EstJson(ca.zone.human_static_s)
      << ",\n     \"zone_human_steps_dynamic_s\": " << EstJson(ca.zone.human_dynamic_s)
      << ",\n     \"zone_any_steps_static_s\": " << EstJson(ca.zone.any_static_s)
      << ",\n     \"zone_any_steps_dynamic_s\": " << EstJson(ca.zone.any_dynamic_s)
      << ",\n     \"closer_rate\": " << EstJson(ca.closer_rate)
      << ",\n     \"collisions\": " << ca.collisions
      << ", \"collisions_pedestrian_driven\": " << ca.collisions_pedestrian_driven
      << ",\n     \"min_dists_m\": [";
    for (size_t i = 0; i < ca.min_dists_m.size(); ++i)
      o << (i ? ", " : "") << JsonNumber(ca.min_dists_m[i]);
    o << "]}";
  }
  o << "\n  ],\n";
  o << "  \"d_avg_m\": " << EstJson(a.d_avg_m) << ",\n";
  o << "  \"t_avg_s\": " << EstJson(a.t_avg_s) << ",\n";
  o << "  \"t_avg_any_steps_static_s\": " << JsonNumber(a.t_avg_any_static_s) << ",\n";
  o << "  \"t_avg_any_steps_dynamic_s\": " << JsonNumber(a.t_avg_any_dynamic_s) << ",\n";
  o << "  \"collisions\": {\"human\": " << a.collisions_human
    << ", \"static\": " << a.collisions_static
    << ", \"pedestrian_driven\": " << a.collisions_pedestrian_driven << "},\n";
  o << "  \"disagreements\": {\"laser_only\": " << a.laser_only
    << ", \"geometry_only\": " << a.geometry_only
    << ", \"server_contact_mismatches\": " << a.server_contact_mismatches
    << ", \"zone_flag_mismatches\": " << a.zone_flag_mismatches << "},\n";
  o << "  \"samples\": {\"accepted\": " << a.samples << ", \"duplicates\": " << a.duplicates
    << ", \"malformed\": " << a.malformed << ", \"gaps\": " << a.gaps
    << ", \"rejected\": " << a.rejected_samples << "}\n}\n";
  return o.str();
}

Status AggregateFromJson(const JsonValue& j, const std::string& source, AggregateResult* out) {
  if (!j.is_object()) return Status::Corrupt(source + ": result JSON is not an object");
  const std::string fmt = j.StringOr("format", "");
  if (fmt != kResultFormat)
    return Status::Corrupt(source + ": field 'format' is '" + fmt + "', expected '" +
                           kResultFormat + "'");
  AggregateResult a;
  a.config.label = j.StringOr("label", source);
  a.config.variant = j.StringOr("variant", "");
  a.config.profile = j.StringOr("profile", "");
  a.config.set_name = j.StringOr("set", "");
  a.config.closer_threshold_m = j.NumberOr("closer_threshold_m", 1.5);
  a.config.mean_interval = j.StringOr("mean_interval", "") == "bootstrap" ? MeanInterval::kBootstrap
                                                                          : MeanInterval::kStudentT;
  a.own_zone =
      j.StringOr("own_zone", "static") == "dynamic" ? ZoneKind::kDynamic : ZoneKind::kStatic;
  a.episodes = IntOr(j, "episodes", 0);
  a.complete = IntOr(j, "complete", 0);
  a.incomplete = IntOr(j, "incomplete", 0);
  if (const JsonValue* c = j.Find("counts")) {
    a.success = IntOr(*c, "success", 0);
    a.collision = IntOr(*c, "collision", 0);
    a.timeout = IntOr(*c, "timeout", 0);
    a.error = IntOr(*c, "error", 0);
  }
  a.success_rate = EstFrom(j.Find("success_rate"));
  a.collision_rate = EstFrom(j.Find("collision_rate"));
  a.timeout_rate = EstFrom(j.Find("timeout_rate"));
  a.time_to_goal_s = EstFrom(j.Find("time_to_goal_s"));
  a.steps_to_goal = EstFrom(j.Find("steps_to_goal"));
  a.path_length_m = EstFrom(j.Find("path_length_m"));
  a.path_efficiency = EstFrom(j.Find("path_efficiency"));
  a.spl = EstFrom(j.Find("spl"));
  if (const JsonValue* cl = j.Find("classes")) {
    if (!cl->is_array()) return Status::Corrupt(source + ": field 'classes' is not an array");
    for (const JsonValue& cj : cl->array()) {
      if (!cj.is_object()) return Status::Corrupt(source + ": a 'classes' entry is not an object");
      ClassAggregate ca;
      ca.name = cj.StringOr("name", "");
      ca.episodes_present = IntOr(cj, "episodes_present", 0);
      ca.min_dist_m = EstFrom(cj.Find("min_dist_m"));
      ca.zone_own_s = EstFrom(cj.Find("zone_own_s"));
      ca.zone.human_static_s = EstFrom(cj.Find("zone_human_steps_static_s"));
      ca.zone.human_dynamic_s = EstFrom(cj.Find("zone_human_steps_dynamic_s"));
      ca.zone.any_static_s = EstFrom(cj.Find("zone_any_steps_static_s"));
      ca.zone.any_dynamic_s = EstFrom(cj.Find("zone_any_steps_dynamic_s"));
      ca.closer_rate = EstFrom(cj.Find("closer_rate"));
      ca.collisions = IntOr(cj, "collisions", 0);
      ca.collisions_pedestrian_driven = IntOr(cj, "collisions_pedestrian_driven", 0);
      if (const JsonValue* md = cj.Find("min_dists_m"))
        for (const JsonValue& v : md->array())
          if (v.is_number()) ca.min_dists_m.push_back(v.number());
      a.classes.push_back(std::move(ca));
    }
  }
  a.d_avg_m = EstFrom(j.Find("d_avg_m"));
  a.t_avg_s = EstFrom(j.Find("t_avg_s"));
  a.t_avg_any_static_s = j.NumberOr("t_avg_any_steps_static_s", kNaN);
  a.t_avg_any_dynamic_s = j.NumberOr("t_avg_any_steps_dynamic_s", kNaN);
  if (const JsonValue* c = j.Find("collisions")) {
    a.collisions_human = IntOr(*c, "human", 0);
    a.collisions_static = IntOr(*c, "static", 0);
    a.collisions_pedestrian_driven = IntOr(*c, "pedestrian_driven", 0);
  }
  if (const JsonValue* d = j.Find("disagreements")) {
    a.laser_only = IntOr(*d, "laser_only", 0);
    a.geometry_only = IntOr(*d, "geometry_only", 0);
    a.server_contact_mismatches = IntOr(*d, "server_contact_mismatches", 0);
    a.zone_flag_mismatches = IntOr(*d, "zone_flag_mismatches", 0);
  }
  if (const JsonValue* s = j.Find("samples")) {
    a.samples = IntOr(*s, "accepted", 0);
    a.duplicates = IntOr(*s, "duplicates", 0);
    a.malformed = IntOr(*s, "malformed", 0);
    a.gaps = IntOr(*s, "gaps", 0);
    a.rejected_samples = IntOr(*s, "rejected", 0);
  }
  *out = std::move(a);
  return Status::Ok();
}

Status LoadAggregateJson(const std::string& path, AggregateResult* out) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadTextFile(path, &text));
  JsonValue j;
  const Status st = ParseJson(text, &j);
  if (!st.ok()) return Status::Corrupt(path + ": " + st.message());
  return AggregateFromJson(j, path, out);
}

std::string EpisodeJsonLine(const EpisodeResult& r) {
  std::ostringstream o;
  o << "{\"server\": " << JsonString(r.key.server) << ", \"env\": " << r.key.env
    << ", \"episode\": " << U64(r.key.episode) << ", \"seed\": " << U64(r.seed)
    << ", \"scenario\": " << JsonString(r.scenario)
    << ", \"outcome\": " << JsonString(OutcomeLabel(r.outcome))
    << ", \"complete\": " << (r.complete ? "true" : "false")
    << ", \"reason\": " << JsonString(r.incomplete_reason) << ", \"steps\": " << r.steps
    << ", \"dt_s\": " << JsonNumber(r.dt_s)
    << ", \"path_length_m\": " << JsonNumber(r.path_length_m)
    << ", \"server_path_length_m\": " << JsonNumber(r.server_path_length_m)
    << ", \"start_goal_m\": " << JsonNumber(r.start_goal_m) << ", \"samples\": " << r.samples
    << ", \"duplicates\": " << r.duplicates << ", \"malformed\": " << r.malformed
    << ", \"gaps\": " << r.gaps << ", \"contact_steps\": " << r.contact_steps
    << ", \"first_contact_step\": " << r.first_contact_step
    << ", \"disagreement\": " << JsonString(DisagreementName(r.disagreement))
    << ", \"server_contact_mismatches\": " << r.server_contact_mismatches
    << ", \"zone_flag_mismatches\": " << r.zone_flag_mismatches;
  if (r.collision.with != CollisionObject::kNone)
    o << ", \"collision\": {\"with\": " << JsonString(CollisionObjectName(r.collision.with))
      << ", \"class\": " << r.collision.class_index
      << ", \"robot_closing_mps\": " << JsonNumber(r.collision.robot_closing_mps)
      << ", \"human_closing_mps\": " << JsonNumber(r.collision.human_closing_mps)
      << ", \"robot_speed_mps\": " << JsonNumber(r.collision.robot_speed_mps) << "}";
  o << ", \"classes\": [";
  for (size_t c = 0; c < r.classes.size(); ++c) {
    const ClassEpisodeStats& cs = r.classes[c];
    o << (c ? ", " : "")
      << "{\"name\": " << JsonString(c < r.class_names.size() ? r.class_names[c] : "")
      << ", \"present\": " << (cs.present ? "true" : "false") << ", \"count\": " << cs.count
      << ", \"min_dist_m\": " << JsonNumber(cs.min_dist_m)
      << ", \"start_m\": " << JsonNumber(cs.start_dist_m)
      << ", \"end_m\": " << JsonNumber(cs.end_dist_m) << ", \"hs\": " << cs.human_steps_static
      << ", \"hd\": " << cs.human_steps_dynamic << ", \"as\": " << cs.any_steps_static
      << ", \"ad\": " << cs.any_steps_dynamic
      << ", \"closer\": " << (cs.closer_than_threshold ? "true" : "false") << "}";
  }
  o << "]}\n";
  return o.str();
}

Status EpisodeFromJson(const JsonValue& j, EpisodeResult* out) {
  if (!j.is_object()) return Status::Corrupt("episode line is not an object");
  if (!j.Find("server") || !j.Find("episode") || !j.Find("outcome"))
    return Status::Corrupt("episode line lacks server/episode/outcome");
  EpisodeResult r;
  r.key.server = j.StringOr("server", "");
  r.key.env = uint32_t(IntOr(j, "env", 0));
  r.key.episode = U64Or(j, "episode", 0);
  r.seed = U64Or(j, "seed", 0);
  r.scenario = j.StringOr("scenario", "");
  if (!ParseOutcomeLabel(j.StringOr("outcome", ""), &r.outcome))
    return Status::Corrupt("episode line: unknown outcome '" + j.StringOr("outcome", "") + "'");
  r.complete = j.BoolOr("complete", false);
  r.incomplete_reason = j.StringOr("reason", "");
  r.steps = int32_t(IntOr(j, "steps", 0));
  r.dt_s = j.NumberOr("dt_s", 0.1);
  r.time_s = double(r.steps) * r.dt_s;
  r.path_length_m = j.NumberOr("path_length_m", kNaN);
  r.server_path_length_m = j.NumberOr("server_path_length_m", kNaN);
  r.start_goal_m = j.NumberOr("start_goal_m", kNaN);
  r.samples = IntOr(j, "samples", 0);
  r.duplicates = IntOr(j, "duplicates", 0);
  r.malformed = IntOr(j, "malformed", 0);
  r.gaps = IntOr(j, "gaps", 0);
  r.contact_steps = IntOr(j, "contact_steps", 0);
  r.first_contact_step = int32_t(IntOr(j, "first_contact_step", -1));
  r.server_contact_mismatches = IntOr(j, "server_contact_mismatches", 0);
  r.zone_flag_mismatches = IntOr(j, "zone_flag_mismatches", 0);
  const std::string d = j.StringOr("disagreement", "none");
  r.disagreement = d == "laser_only"      ? Disagreement::kLaserOnly
                   : d == "geometry_only" ? Disagreement::kGeometryOnly
                                          : Disagreement::kNone;
  if (const JsonValue* cj = j.Find("collision")) {
    if (!cj->is_object() || !ParseCollisionObjectName(cj->StringOr("with", ""), &r.collision.with))
      return Status::Corrupt("episode line: malformed 'collision'");
    r.collision.class_index = int32_t(IntOr(*cj, "class", -1));
    r.collision.robot_closing_mps = cj->NumberOr("robot_closing_mps", kNaN);
    r.collision.human_closing_mps = cj->NumberOr("human_closing_mps", kNaN);
    r.collision.robot_speed_mps = cj->NumberOr("robot_speed_mps", kNaN);
  }
  if (const JsonValue* cl = j.Find("classes")) {
    for (const JsonValue& cj : cl->array()) {
      ClassEpisodeStats cs;
      cs.present = cj.BoolOr("present", false);
      cs.count = int32_t(IntOr(cj, "count", 0));
      cs.min_dist_m = cj.NumberOr("min_dist_m", kNaN);
      cs.start_dist_m = cj.NumberOr("start_m", kNaN);
      cs.end_dist_m = cj.NumberOr("end_m", kNaN);
      cs.human_steps_static = IntOr(cj, "hs", 0);
      cs.human_steps_dynamic = IntOr(cj, "hd", 0);
      cs.any_steps_static = IntOr(cj, "as", 0);
      cs.any_steps_dynamic = IntOr(cj, "ad", 0);
      cs.closer_than_threshold = cj.BoolOr("closer", false);
      r.class_names.push_back(cj.StringOr("name", ""));
      r.classes.push_back(cs);
    }
  }
  *out = std::move(r);
  return Status::Ok();
}

Status LoadEpisodeLines(const std::string& path, std::vector<EpisodeResult>* out,
                        int64_t* bad_lines) {
  out->clear();
  if (bad_lines) *bad_lines = 0;
  std::ifstream in(path);
  if (!in) return Status::Ok();
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    JsonValue j;
    EpisodeResult r;
    if (!ParseJson(line, &j).ok() || !EpisodeFromJson(j, &r).ok()) {
      if (bad_lines) ++*bad_lines;
      continue;
    }
    out->push_back(std::move(r));
  }
  return Status::Ok();
}

std::string TableOneMarkdown(const std::vector<AggregateResult>& results, bool with_paper) {
  std::ostringstream o;
  o << "| planner | time s | path m | coll % | succ % | d_a | d_c | d_e | d_avg | t_a | t_c | t_e "
       "| t_avg |\n";
  o << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto ours_row = [&o](const AggregateResult& a) {
    o << "| " << a.config.label << " | " << Fmt(a.time_to_goal_s.value, 2) << " | "
      << Fmt(a.path_length_m.value, 2) << " | " << Pct(a.collision_rate) << " | "
      << Pct(a.success_rate);
    for (const char* n : {"adult", "child", "elder"}) o << " | " << Fmt(ClassValue(a, n, true), 2);
    o << " | " << Fmt(a.d_avg_m.value, 2);
    for (const char* n : {"adult", "child", "elder"}) o << " | " << Fmt(ClassValue(a, n, false), 2);
    o << " | " << Fmt(a.t_avg_s.value, 2) << " |\n";
  };
  std::vector<bool> used(results.size(), false);
  for (const PaperRow& p : PaperTableOne()) {
    if (with_paper) {
      o << "| " << p.planner << " | " << Fmt(p.time_s, 2) << " | " << Fmt(p.path_m, 2) << " | "
        << Fmt(p.collision_pct, 2) << " | " << Fmt(p.success_pct, 2);
      for (double d : p.d) o << " | " << Fmt(d, 2);
      o << " | " << Fmt(p.d_avg, 2);
      for (double t : p.t) o << " | " << Fmt(t, 2);
      o << " | " << Fmt(p.t_avg, 2) << " |\n";
    }
    for (size_t i = 0; i < results.size(); ++i)
      if (!used[i] && results[i].config.variant == p.variant) {
        ours_row(results[i]);
        used[i] = true;
      }
  }
  for (size_t i = 0; i < results.size(); ++i)
    if (!used[i]) ours_row(results[i]);
  o << "\nTimes are sim seconds (steps × dt) over successful episodes; the authors logged "
       "steps × 0.11 s. t_* (Table I convention): human-steps inside each row's own reward "
       "zone (static for raw and sz, dynamic for dz) [s per episode]. Means per class over "
       "the episodes in which the class is present. Rates over complete episodes.\n";

  o << "\n**95% intervals** (Wilson for rates; "
    << (results.empty() || results[0].config.mean_interval == MeanInterval::kStudentT ? "Student t"
                                                                                      : "bootstrap")
    << " for means; bootstrap over episodes for d_avg and t_avg). SPL: success weighted by "
       "path efficiency l / max(p, l), l the straight start–goal distance, p the path "
       "(Anderson et al. 2018), over all episodes.\n\n";
  o << "| planner | set | episodes | succ % | coll % | timeout % | time s | path m | d_avg m | "
       "t_avg s | SPL |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const AggregateResult& a : results)
    o << "| " << a.config.label << " | " << a.config.set_name << " | " << a.complete << " | "
      << PctCi(a.success_rate) << " | " << PctCi(a.collision_rate) << " | " << PctCi(a.timeout_rate)
      << " | " << MeanCi(a.time_to_goal_s, 2) << " | " << MeanCi(a.path_length_m, 2) << " | "
      << MeanCi(a.d_avg_m, 2) << " | " << MeanCi(a.t_avg_s, 2) << " | " << MeanCi(a.spl, 3)
      << " |\n";

  o << "\n**Zone time per class, both conventions** [s per episode]. human-steps: a step "
       "with two humans of the class in their zones counts twice (the authors'); any-step: a "
       "step counts once when any human of the class has the robot in its zone (plain). "
       "P(d < threshold): share of runs (episodes) in which the robot came closer than the "
       "threshold to a human of the class (Fig. 4).\n\n";
  o << "| planner | class | episodes | min dist m | human-steps static | human-steps dynamic | "
       "any-step static | any-step dynamic | own (Table I) | P(d < thr) % |\n"
       "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const AggregateResult& a : results) {
    for (const ClassAggregate& c : a.classes)
      o << "| " << a.config.label << " | " << c.name << " | " << c.episodes_present << " | "
        << MeanCi(c.min_dist_m, 2) << " | " << Fmt(c.zone.human_static_s.value, 2) << " | "
        << Fmt(c.zone.human_dynamic_s.value, 2) << " | " << Fmt(c.zone.any_static_s.value, 2)
        << " | " << Fmt(c.zone.any_dynamic_s.value, 2) << " | " << Fmt(c.zone_own_s.value, 2)
        << " (" << ZoneKindName(a.own_zone) << ") | " << PctCi(c.closer_rate) << " |\n";
    o << "| " << a.config.label << " | *avg* | | " << Fmt(a.d_avg_m.value, 2) << " | | | "
      << Fmt(a.t_avg_any_static_s, 2) << " | " << Fmt(a.t_avg_any_dynamic_s, 2) << " | "
      << Fmt(a.t_avg_s.value, 2) << " | |\n";
  }

  std::vector<std::string> names;
  for (const AggregateResult& a : results)
    for (const ClassAggregate& c : a.classes)
      if (std::find(names.begin(), names.end(), c.name) == names.end()) names.push_back(c.name);
  o << "\n**Collisions by what they hit**: at the collision, the nearest object to the "
       "robot's centre (a person's body, or static geometry); per class, the collisions and "
       "in brackets those the person drove: the person's velocity towards the robot, along "
       "the line of centres, exceeded the robot's towards the person (the pedestrians ignore "
       "the robot).\n\n| planner | collisions | static";
  for (const std::string& n : names) o << " | " << n;
  o << " | pedestrian-driven |\n|---|---|---";
  for (size_t k = 0; k < names.size(); ++k) o << "|---";
  o << "|---|\n";
  for (const AggregateResult& a : results) {
    o << "| " << a.config.label << " | " << a.collision << " | " << a.collisions_static;
    for (const std::string& n : names) {
      const int i = a.ClassIndex(n);
      if (i < 0) {
        o << " | –";
        continue;
      }
      const ClassAggregate& c = a.classes[size_t(i)];
      o << " | " << c.collisions << " (" << c.collisions_pedestrian_driven << ")";
    }
    o << " | " << a.collisions_pedestrian_driven << " of " << a.collisions_human << " |\n";
  }

  o << "\n**Integrity**: incomplete episodes (gaps, a server that died) are excluded from "
       "every rate and mean. laser-only: the server's laser rule said collision without "
       "geometric contact; geometry-only: the discs overlapped without a laser collision.\n\n";
  o << "| planner | episodes | complete | incomplete | laser-only | geometry-only | malformed "
       "samples | duplicate samples | gaps | rejected samples |\n"
       "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const AggregateResult& a : results)
    o << "| " << a.config.label << " | " << a.episodes << " | " << a.complete << " | "
      << a.incomplete << " | " << a.laser_only << " | " << a.geometry_only << " | " << a.malformed
      << " | " << a.duplicates << " | " << a.gaps << " | " << a.rejected_samples << " |\n";
  return o.str();
}

Status WriteTextFile(const std::string& path, const std::string& text) {
  return WriteFileAtomic(path, text);
}

Status AppendTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::app);
  if (!out) return Status::IoError(path + ": cannot open for appending");
  out << text;
  out.flush();
  if (!out) return Status::IoError(path + ": append failed");
  return Status::Ok();
}

Status ReadTextFile(const std::string& path, std::string* text) {
  return ReadWholeFile(path, "file", kMaxTextFileBytes, text);
}

std::string FloorLine(const AggregateResult& r) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "**Straight-to-goal floor** (%s, %lld episodes): success %.1f %% [%.1f, %.1f], "
                "collision %.1f %%, timeout %.1f %%",
                r.config.set_name.c_str(), static_cast<long long>(r.complete),
                100.0 * r.success_rate.value, 100.0 * r.success_rate.lo, 100.0 * r.success_rate.hi,
                100.0 * r.collision_rate.value, 100.0 * r.timeout_rate.value);
  return buf;
}

}  // namespace eval
}  // namespace navsafe
