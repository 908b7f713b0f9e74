// navsafe-eval: the evaluator process.
//
//   navsafe-eval replay  --records A.navrec[,B.navrec] [--config P.pbtxt] [--label L]
//                        [--variant raw|sz|dz] [--set NAME] [--out-dir DIR] [--bootstrap-means]
//       metrics of recorded episodes -> DIR/episodes.csv, result.json, table.md
//   navsafe-eval compare A.json B.json ... [--no-paper] [--out table.md]
//       several result files side by side, with the paper's Table I
//   navsafe-eval report  --result A.json ... [--tracks LABEL=FILE.navrec ...]
//                        [--training-log LABEL=FILE.jsonl ...] [--config P.pbtxt]
//                        [--title T] --out report.html
//       one self-contained HTML page; render it with headless chromium:
//       chromium --headless --no-sandbox --disable-gpu --screenshot=out.png
//                --window-size=1200,1600 file://$PWD/report.html
//   navsafe-eval serve-replay --records FILE [--port P] [--bind ADDR] [--rate HZ] [--loop]
//                        [--duration S] [--config P.pbtxt]
//       the live monitor (/ , /metrics, /events) fed from a record at `rate`
//       samples per second (demos and checks without DDS)
//   navsafe-eval live | benchmark ...   (DDS; see --help of each, docs/evaluation.md)
//
// Exit status: 0 ok, 1 runtime error, 2 usage error.
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "navsafe/common/cli.h"
#include "navsafe/common/file_io.h"
#include "navsafe/common/model.h"
#include "navsafe/common/scenario.h"
#include "navsafe/evaluator/aggregate.h"
#include "navsafe/evaluator/env_adapter.h"
#include "navsafe/evaluator/evaluator.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/evaluator/record_replay.h"
#include "navsafe/evaluator/report.h"
#include "navsafe/evaluator/results_io.h"

#ifdef NAVSAFE_EVAL_WITH_DDS
#include "navsafe/evaluator/dds_cli.h"
#endif

namespace {

using namespace navsafe;
using namespace navsafe::eval;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Usage(const char* why = nullptr, FILE* out = stderr) {
  if (why) std::fprintf(stderr, "navsafe-eval: %s\n\n", why);
  std::fprintf(out,
               "usage: navsafe-eval replay --records FILE[,FILE] [--config P] [--label L]\n"
               "                           [--variant raw|sz|dz] [--set NAME] [--out-dir DIR]\n"
               "                           [--bootstrap-means]\n"
               "       navsafe-eval compare A.json B.json ... [--no-paper] [--out FILE.md]\n"
               "       navsafe-eval report --result A.json ... [--tracks LABEL=FILE ...]\n"
               "                           [--training-log LABEL=FILE ...] [--config P]\n"
               "                           [--title T] --out FILE.html\n"
               "       navsafe-eval serve-replay --records FILE [--port P] [--bind ADDR]\n"
               "                           [--rate HZ] [--loop] [--duration S] [--config P]\n"
#ifdef NAVSAFE_EVAL_WITH_DDS
               "       navsafe-eval live --help | navsafe-eval benchmark --help\n"
#endif
  );
  return out == stderr ? 2 : 0;
}

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  size_t p = 0;
  while (p <= s.size()) {
    const size_t q = s.find(sep, p);
    const std::string part = s.substr(p, q == std::string::npos ? std::string::npos : q - p);
    if (!part.empty()) out.push_back(part);
    if (q == std::string::npos) break;
    p = q + 1;
  }
  return out;
}

// LABEL=PATH (or PATH alone: the label is the file name).
std::pair<std::string, std::string> LabelPath(const std::string& a) {
  const size_t eq = a.find('=');
  if (eq != std::string::npos) return {a.substr(0, eq), a.substr(eq + 1)};
  const size_t slash = a.find_last_of('/');
  return {slash == std::string::npos ? a : a.substr(slash + 1), a};
}

// Options from a profile: own-zone radii, zone model, arena walls.
Status ProfileOptions(const std::string& config, ReplayOptions* opt,
                      std::vector<std::pair<std::string, double>>* zones) {
  if (config.empty()) return Status::Ok();
  Model m;
  NAVSAFE_RETURN_IF_ERROR(LoadModel(config, &m));
  opt->class_static_zone_m = ClassStaticZones(m);
  opt->zones = ZoneParamsFromModel(m);
  std::shared_ptr<const StaticWorld> world;
  NAVSAFE_RETURN_IF_ERROR(BuildConfigWorld(m, &world));
  opt->walls = world->segments();
  if (zones)
    for (const PedClass& c : m.classes) zones->emplace_back(c.name, c.static_zone_m);
  return Status::Ok();
}

int Fail(const Status& st) {
  std::fprintf(stderr, "navsafe-eval: %s\n", st.ToString().c_str());
  return 1;
}

int CmdReplay(int argc, char** argv) {
  std::vector<std::string> records;
  std::string config, out_dir = ".";
  AggregateConfig ac;
  ac.label = "";
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](std::string* v) {
      if (i + 1 >= argc) return false;
      *v = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--records" && next(&v)) {
      for (const auto& r : Split(v, ',')) records.push_back(r);
    } else if (a == "--config" && next(&v)) {
      config = v;
    } else if (a == "--label" && next(&v)) {
      ac.label = v;
    } else if (a == "--variant" && next(&v)) {
      if (v != "raw" && v != "sz" && v != "dz") return Usage("--variant must be raw, sz or dz");
      ac.variant = v;
    } else if (a == "--set" && next(&v)) {
      ac.set_name = v;
    } else if (a == "--out-dir" && next(&v)) {
      out_dir = v;
    } else if (a == "--bootstrap-means") {
      ac.mean_interval = MeanInterval::kBootstrap;
    } else {
      return Usage(("replay: unknown or incomplete argument '" + a + "'").c_str());
    }
  }
  if (records.empty()) return Usage("replay: --records is required");
  if (ac.label.empty()) ac.label = "ours-" + ac.variant;
  ReplayOptions opt;
  Status st = ProfileOptions(config, &opt, nullptr);
  if (!st.ok()) return Fail(st);
  Aggregator agg(ac);
  int64_t rejected = 0;
  for (const std::string& r : records) {
    std::vector<EpisodeResult> eps;
    ReplayStats rs;
    opt.source = r;
    st = ReplayRecordFile(r, opt, &eps, &rs);
    if (!st.ok()) return Fail(st);
    if (rs.read.truncated)
      std::fprintf(stderr,
                   "navsafe-eval: %s: the stream ends inside an entry (a truncated tail, or a "
                   "corrupt length): %lld entries read, the rest ignored\n",
                   r.c_str(), static_cast<long long>(rs.read.entries));
    if (rs.bad_headers > 0)
      std::fprintf(stderr, "navsafe-eval: %s: %lld episode(s) skipped: invalid header\n", r.c_str(),
                   static_cast<long long>(rs.bad_headers));
    if (rs.read.orphan_entries > 0)
      std::fprintf(stderr, "navsafe-eval: %s: %lld entries outside an episode skipped\n", r.c_str(),
                   static_cast<long long>(rs.read.orphan_entries));
    rejected += rs.rejected;
    for (const auto& e : eps) agg.Add(e);
  }
  AggregateResult a = agg.Compute();
  a.rejected_samples = rejected;
  st = MakeOutDir(out_dir);
  if (!st.ok()) return Fail(st);
  for (const auto& [name, text] :
       {std::make_pair(std::string("episodes.csv"), EpisodesCsv(agg.episodes())),
        std::make_pair(std::string("result.json"), AggregateJson(a)),
        std::make_pair(std::string("table.md"), TableOneMarkdown({a})),
        std::make_pair(std::string("table1.md"), TableOneMarkdown({a}))}) {
    st = WriteTextFile(out_dir + "/" + name, text);
    if (!st.ok()) return Fail(st);
  }
  std::printf("%s\n", TableOneMarkdown({a}).c_str());
  std::printf("wrote %s/episodes.csv, result.json, table.md (%lld episodes, %lld complete)\n",
              out_dir.c_str(), (long long)a.episodes, (long long)a.complete);
  return 0;
}

int CmdCompare(int argc, char** argv) {
  std::vector<AggregateResult> rs;
  bool paper = true;
  std::string out;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--no-paper") {
      paper = false;
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (a.rfind("--", 0) == 0) {
      return Usage(("compare: unknown argument '" + a + "'").c_str());
    } else {
      AggregateResult r;
      const Status st = LoadAggregateJson(a, &r);
      if (!st.ok()) return Fail(st);
      rs.push_back(std::move(r));
    }
  }
  if (rs.empty()) return Usage("compare: give at least one result JSON");
  const std::string md = TableOneMarkdown(rs, paper);
  std::printf("%s", md.c_str());
  if (!out.empty()) {
    const Status st = WriteTextFile(out, md);
    if (!st.ok()) return Fail(st);
  }
  return 0;
}

int CmdReport(int argc, char** argv) {
  ReportInput in;
  std::string out, config;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage(("report: '" + a + "' needs a value").c_str());
    const std::string v = argv[++i];
    if (a == "--result") {
      AggregateResult r;
      const Status st = LoadAggregateJson(v, &r);
      if (!st.ok()) return Fail(st);
      in.results.push_back(std::move(r));
    } else if (a == "--tracks") {
      const auto lp = LabelPath(v);
      const Status st = LoadTracks(lp.second, lp.first, &in.tracks);
      if (!st.ok()) return Fail(st);
    } else if (a == "--training-log") {
      const auto lp = LabelPath(v);
      TrainingCurve c;
      int64_t bad = 0;
      const Status st = LoadTrainingLog(lp.second, lp.first, &c, &bad);
      if (!st.ok()) return Fail(st);
      if (bad > 0)
        std::fprintf(stderr, "navsafe-eval: %s: %lld unparsable line(s) skipped\n",
                     lp.second.c_str(), (long long)bad);
      in.curves.push_back(std::move(c));
    } else if (a == "--config") {
      config = v;
    } else if (a == "--title") {
      in.title = v;
    } else if (a == "--subtitle") {
      in.subtitle = v;
    } else if (a == "--out") {
      out = v;
    } else {
      return Usage(("report: unknown argument '" + a + "'").c_str());
    }
  }
  if (out.empty()) return Usage("report: --out is required");
  if (!config.empty()) {
    ReplayOptions unused;
    const Status st = ProfileOptions(config, &unused, &in.class_zone_m);
    if (!st.ok()) return Fail(st);
  } else {
    in.class_zone_m = {{"adult", 1.0}, {"child", 1.2}, {"elder", 1.5}};  // SPEC §3 defaults
  }
  if (!in.results.empty()) in.threshold_m = in.results[0].config.closer_threshold_m;
  const Status st = WriteTextFile(out, RenderReport(in));
  if (!st.ok()) return Fail(st);
  std::printf("wrote %s (%zu result(s), %zu track(s), %zu training log(s))\n", out.c_str(),
              in.results.size(), in.tracks.size(), in.curves.size());
  return 0;
}

int CmdServeReplay(int argc, char** argv) {
  std::string records, bind = "127.0.0.1", config;
  int port = 0;
  double rate = 100.0, duration = 0.0;
  bool loop = false;
  std::string err;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--records" && (v = val()))
      records = v;
    else if (a == "--port" && (v = val())) {
      long long n = 0;
      if (!ParseIntArg("--port", v, 0, 65535, &n, &err))
        return Usage(("serve-replay: " + err).c_str());
      port = static_cast<int>(n);
    } else if (a == "--bind" && (v = val()))
      bind = v;
    else if (a == "--rate" && (v = val())) {
      if (!ParseDoubleArg("--rate", v, 0.001, 1e6, &rate, &err))
        return Usage(("serve-replay: " + err).c_str());
    } else if (a == "--duration" && (v = val())) {
      if (!ParseDoubleArg("--duration", v, 0, 1e9, &duration, &err))
        return Usage(("serve-replay: " + err).c_str());
    } else if (a == "--config" && (v = val()))
      config = v;
    else if (a == "--loop")
      loop = true;
    else
      return Usage(("serve-replay: unknown or incomplete argument '" + a + "'").c_str());
  }
  if (records.empty()) return Usage("serve-replay: --records is required");
  if (!(rate > 0)) return Usage("serve-replay: --rate must be > 0");
  ReplayOptions prof;  // zones and walls for the scene
  {
    const Status pst = ProfileOptions(config, &prof, nullptr);
    if (!pst.ok()) return Fail(pst);
  }
  MonitorConfig mc;
  mc.bind_address = bind;
  mc.port = port;
  Monitor mon(mc);
  Status st = mon.Start();
  if (!st.ok()) return Fail(st);
  std::printf("live page: %s  (metrics: %smetrics)\n", mon.url().c_str(), mon.url().c_str());
  std::fflush(stdout);
  EvaluatorConfig ec;
  Evaluator ev(ec);
  st = ev.Open();
  if (!st.ok()) return Fail(st);
  ev.SetMonitor(&mon.state());
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&t0] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  int64_t fed = 0;
  uint64_t pass = 0;
  do {
    EpisodeKey key{"replay", 0, 0};
    EpisodeInfo info;
    WorldSample sample;
    RecordCallbacks cb;
    cb.on_header = [&](const record::EpisodeHeader& h) {
      key.episode = pass * 1000000 + h.episode_id();
      info = InfoFromHeader(h);
      if (prof.class_static_zone_m.size() == info.class_names.size())
        info.class_static_zone_m = prof.class_static_zone_m;
      info.zones = prof.zones;
      info.walls = prof.walls;
      ev.OnEpisodeStart(key, info, elapsed());
    };
    cb.on_step = [&](const record::StepRecord& r) {
      if (g_stop) return;
      SampleFromStepRecord(r, &sample);
      ev.OnSample(key, sample, elapsed());
      ++fed;
      const double due = double(fed) / rate;
      const double now = elapsed();
      if (due > now) std::this_thread::sleep_for(std::chrono::duration<double>(due - now));
    };
    cb.on_footer = [&](const record::EpisodeFooter& f) {
      ev.OnEpisodeEnd(key, EndFromFooter(f), elapsed());
    };
    st = ReadRecordFile(records, cb, nullptr);
    if (!st.ok()) return Fail(st);
    ++pass;
  } while (loop && !g_stop && (duration <= 0 || elapsed() < duration));
  while (!g_stop && duration > 0 && elapsed() < duration)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ev.Flush("replay stopped", elapsed());
  mon.Stop();
  std::printf("%s\n",
              TableOneMarkdown(std::vector<AggregateResult>{ev.Aggregate()}, false).c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage();
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const std::string cmd = argv[1];
  const bool own_help = cmd == "live" || cmd == "benchmark";  // they list their options
  if (!own_help && navsafe::WantsHelp(argc, argv)) return Usage(nullptr, stdout);
  if (cmd == "replay") return CmdReplay(argc - 2, argv + 2);
  if (cmd == "compare") return CmdCompare(argc - 2, argv + 2);
  if (cmd == "report") return CmdReport(argc - 2, argv + 2);
  if (cmd == "serve-replay") return CmdServeReplay(argc - 2, argv + 2);
#ifdef NAVSAFE_EVAL_WITH_DDS
  if (cmd == "live") return navsafe::eval::CmdLive(argc - 2, argv + 2, &g_stop);
  if (cmd == "benchmark") return navsafe::eval::CmdBenchmark(argc - 2, argv + 2, &g_stop);
#endif
  if (cmd == "help") return Usage(nullptr, stdout);
  return Usage(("unknown command '" + cmd + "'").c_str());
}
