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

#include "navsafe/common/cli_app.h"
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
namespace cli = navsafe::cli;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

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

struct ReplayArgs {
  std::vector<std::string> records;
  std::string config, out_dir = ".";
  AggregateConfig ac;
  bool bootstrap = false;
};

void AddReplay(CLI::App* app, ReplayArgs* a) {
  CLI::App* c = app->add_subcommand(
      "replay", "Metrics of recorded episodes -> DIR/episodes.csv, result.json, table.md");
  a->ac.label = "";
  cli::AddParsed(
      c, "--records",
      [a](const std::string& v) {
        for (const auto& r : Split(v, ',')) a->records.push_back(r);
        return std::string();
      },
      "Record files (comma-separated; repeatable)", "FILE[,FILE]")
      ->required()
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->trigger_on_parse();
  cli::AddString(c, {"--env", {"--config"}}, &a->config,
                 "Env profile: own zones, zone model, walls", "PROFILE");
  cli::AddString(c, "--label", &a->ac.label, "Row label (default ours-VARIANT)", "L");
  cli::AddChoice(c, "--variant", &a->ac.variant, {"raw", "sz", "dz"}, "The policy's variant");
  cli::AddString(c, "--set", &a->ac.set_name, "Name of the episode set", "NAME");
  cli::AddString(c, "--out-dir", &a->out_dir, "Output directory", "DIR");
  cli::AddFlag(c, "--bootstrap-means", &a->bootstrap, "Bootstrap intervals for the means");
}

int CmdReplay(ReplayArgs& args) {
  std::vector<std::string>& records = args.records;
  const std::string& config = args.config;
  const std::string& out_dir = args.out_dir;
  AggregateConfig& ac = args.ac;
  if (args.bootstrap) ac.mean_interval = MeanInterval::kBootstrap;
  if (records.empty()) {
    std::fprintf(
        stderr, "navsafe-eval replay: --records names no file\nsee 'navsafe-eval replay --help'\n");
    return 2;
  }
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

struct CompareArgs {
  std::vector<std::string> files;
  bool no_paper = false;
  std::string out;
};

void AddCompare(CLI::App* app, CompareArgs* a) {
  CLI::App* c =
      app->add_subcommand("compare", "Several result files side by side, with the paper's Table I");
  c->add_option("results", a->files, "Result JSON files (result.json)")
      ->type_name("A.json")
      ->required();
  cli::AddFlag(c, "--no-paper", &a->no_paper, "Leave the paper's rows out");
  cli::AddString(c, "--out", &a->out, "Also write the table to this file", "FILE.md");
}

int CmdCompare(const CompareArgs& args) {
  std::vector<AggregateResult> rs;
  const bool paper = !args.no_paper;
  const std::string& out = args.out;
  for (const std::string& a : args.files) {
    AggregateResult r;
    const Status st = LoadAggregateJson(a, &r);
    if (!st.ok()) return Fail(st);
    rs.push_back(std::move(r));
  }
  const std::string md = TableOneMarkdown(rs, paper);
  std::printf("%s", md.c_str());
  if (!out.empty()) {
    const Status st = WriteTextFile(out, md);
    if (!st.ok()) return Fail(st);
  }
  return 0;
}

struct ReportArgs {
  std::vector<std::string> results, floors, tracks, logs;
  std::string out, config, title, subtitle;
};

void AddReport(CLI::App* app, ReportArgs* a) {
  CLI::App* c = app->add_subcommand(
      "report",
      "One self-contained HTML page; render it with headless chromium: chromium --headless "
      "--no-sandbox --disable-gpu --screenshot=out.png --window-size=1200,1600 "
      "file://$PWD/report.html");
  cli::AddRepeated(c, "--result", &a->results, "A result JSON (repeatable)", "A.json");
  cli::AddRepeated(c, "--floor", &a->floors,
                   "The straight-to-goal planner's result JSON of a set, drawn beside the "
                   "planners' results of the same set (repeatable; navsafe-bench-policy's "
                   "OUT/floor/result.json)",
                   "F.json");
  cli::AddRepeated(c, "--tracks", &a->tracks, "Episode tracks of a record (repeatable)",
                   "LABEL=FILE.navrec");
  cli::AddRepeated(c, "--training-log", &a->logs, "A training curve (repeatable)",
                   "LABEL=FILE.jsonl");
  cli::AddString(c, {"--env", {"--config"}}, &a->config, "Env profile: the classes' zones",
                 "PROFILE");
  cli::AddString(c, "--title", &a->title, "Page title", "T");
  cli::AddString(c, "--subtitle", &a->subtitle, "Line under the title", "T");
  cli::AddString(c, "--out", &a->out, "The HTML file to write", "FILE.html")->required();
}

int CmdReport(const ReportArgs& args) {
  ReportInput in;
  const std::string& out = args.out;
  const std::string& config = args.config;
  if (!args.title.empty()) in.title = args.title;
  if (!args.subtitle.empty()) in.subtitle = args.subtitle;
  for (const std::string& v : args.results) {
    AggregateResult r;
    const Status st = LoadAggregateJson(v, &r);
    if (!st.ok()) return Fail(st);
    in.results.push_back(std::move(r));
  }
  for (const std::string& v : args.floors) {
    AggregateResult r;
    const Status st = LoadAggregateJson(v, &r);
    if (!st.ok()) return Fail(st);
    in.floors.push_back(std::move(r));
  }
  for (const std::string& v : args.tracks) {
    const auto lp = LabelPath(v);
    const Status st = LoadTracks(lp.second, lp.first, &in.tracks);
    if (!st.ok()) return Fail(st);
  }
  for (const std::string& v : args.logs) {
    const auto lp = LabelPath(v);
    TrainingCurve c;
    int64_t bad = 0;
    const Status st = LoadTrainingLog(lp.second, lp.first, &c, &bad);
    if (!st.ok()) return Fail(st);
    if (bad > 0)
      std::fprintf(stderr, "navsafe-eval: %s: %lld unparsable line(s) skipped\n", lp.second.c_str(),
                   (long long)bad);
    in.curves.push_back(std::move(c));
  }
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

struct ServeReplayArgs {
  std::string records, bind = "127.0.0.1", config;
  int port = 0;
  double rate = 100.0, duration = 0.0;
  bool loop = false;
};

void AddServeReplay(CLI::App* app, ServeReplayArgs* a) {
  CLI::App* c = app->add_subcommand(
      "serve-replay",
      "The live monitor (/ , /metrics, /events) fed from a record at --rate samples per second "
      "(demos and checks without DDS)");
  cli::AddString(c, "--records", &a->records, "The record file", "FILE")->required();
  cli::AddInt(c, "--port", &a->port, 0, 65535, "HTTP port (0: any free port)");
  cli::AddString(c, "--bind", &a->bind, "HTTP address", "ADDR");
  cli::AddDouble(c, "--rate", &a->rate, 0.001, 1e6, "Samples per second");
  cli::AddFlag(c, "--loop", &a->loop, "Replay the record again and again");
  cli::AddDouble(c, "--duration", &a->duration, 0, 1e9, "Seconds to serve (0: until stopped)");
  cli::AddString(c, {"--env", {"--config"}}, &a->config, "Env profile: zones and walls", "PROFILE");
}

int CmdServeReplay(const ServeReplayArgs& args) {
  const std::string& records = args.records;
  const std::string& bind = args.bind;
  const std::string& config = args.config;
  const int port = args.port;
  const double rate = args.rate, duration = args.duration;
  const bool loop = args.loop;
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
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  CLI::App app("The evaluator: metrics of recorded or live episodes, tables and reports.",
               "navsafe-eval");
  cli::Configure(&app);
  app.require_subcommand(1);
  app.footer("Exit status: 0 ok, 1 runtime error, 2 usage error. See docs/evaluation.md.");
  ReplayArgs replay;
  CompareArgs compare;
  ReportArgs report;
  ServeReplayArgs serve;
  AddReplay(&app, &replay);
  AddCompare(&app, &compare);
  AddReport(&app, &report);
  AddServeReplay(&app, &serve);
#ifdef NAVSAFE_EVAL_WITH_DDS
  navsafe::eval::DdsCommands dds(&app);
#endif
  if (argc == 2 && std::string(argv[1]) == "help") {
    std::printf("%s", app.help().c_str());
    return 0;
  }
  if (const int rc = cli::Parse(&app, argc, argv); rc >= 0) return rc;
  if (app.got_subcommand("replay")) return CmdReplay(replay);
  if (app.got_subcommand("compare")) return CmdCompare(compare);
  if (app.got_subcommand("report")) return CmdReport(report);
  if (app.got_subcommand("serve-replay")) return CmdServeReplay(serve);
#ifdef NAVSAFE_EVAL_WITH_DDS
  return dds.Run(&g_stop);
#else
  return 2;
#endif
}
