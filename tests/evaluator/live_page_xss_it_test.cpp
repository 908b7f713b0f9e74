// Issue 28 item 6: strings from the wire (server ids, class names) are text
// on the live page, never markup. A real Monitor serves the page and its
// event stream on 127.0.0.1 with a server id and class names that carry
// <img onerror=...> payloads; headless Chromium (Debian's `chromium`) loads
// the page, runs its script on the events for 8 s (longer on a busy machine) and dumps the DOM. A
// payload that ran would mark <body data-xss=...>; the escaped names must be shown as text. Bounded
// by `timeout`.
#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include "eval_test_util.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

const char* kServer = "srv<img src=x onerror=\"document.body.setAttribute('data-xss','server')\">";
const char* kClass = "adult<img src=x onerror=\"document.body.setAttribute('data-xss','class')\">";

// The page after `timeout_ms` of running on its events (--timeout: the
// event stream never ends, so the load never completes).
std::string DumpDom(const std::string& dir, const std::string& url, int timeout_ms) {
  const std::string out = dir + "/dom.html";
  const std::string cmd =
      "timeout 90 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync "
      "--user-data-dir=" +
      dir + "/profile --timeout=" + std::to_string(timeout_ms) + " --dump-dom " + url + " > " +
      out + " 2> " + dir + "/chromium.log";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::string dom;
  ReadTextFile(out, &dom);
  return dom;
}

bool Drawn(const std::string& dom) {
  return dom.find("<div id=\"metrics\"><table>") != std::string::npos &&
         dom.find("<div class=\"legend\" id=\"legend\"><span>") != std::string::npos;
}

TEST(LivePageXss, ServerIdsAndClassNamesAreTextNotMarkup) {
  if (std::system("command -v chromium > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  }
  MonitorConfig cfg;
  cfg.scene_hz = 20;
  Monitor mon(cfg);
  ASSERT_TRUE(mon.Start().ok());
  const EpisodeKey key{kServer, 0, 1};
  EpisodeInfo info;
  info.class_names = {kClass, "child", "elder"};
  info.class_static_zone_m = {0.5, 0.7, 0.9};
  info.goal = Vec2(3, 3);
  mon.state().OnEpisodeStart(key, info);
  WorldSample s;
  s.step = 3;
  HumanSample h;
  h.class_index = 0;
  h.pos = Vec2(1, 1);
  h.radius_m = 0.3;
  s.humans.push_back(h);
  mon.state().OnSample(key, s);
  EpisodeResult r;
  r.key = {kServer, 0, 0};
  r.outcome = Outcome::kSuccess;
  r.complete = true;
  r.dt_s = 0.1;
  r.class_names = {kClass, "child", "elder"};
  r.classes.resize(3);
  r.classes[0].present = true;
  r.classes[0].min_dist_m = 1.0;
  mon.state().OnEpisodeEnd(r);
  // The scene went out with the payloads (as JSON strings).
  httplib::Client cli("127.0.0.1", mon.port());
  cli.set_read_timeout(5, 0);
  auto scene = cli.Get("/scene.json");
  ASSERT_TRUE(scene);
  ASSERT_NE(scene->body.find("onerror"), std::string::npos) << scene->body;

  const std::string dir = testutil::MakeTempDir("navsafe_live_xss");
  // A busy machine may start Chromium slowly: wait longer until the page
  // has drawn both events (the checks below need a drawn page).
  std::string dom;
  for (int timeout_ms : {8000, 20000}) {
    dom = DumpDom(dir, mon.url(), timeout_ms);
    if (Drawn(dom)) break;
  }
  ASSERT_NE(dom.find("navsafe live evaluator"), std::string::npos) << dom;
  // The page drew the metrics (its script ran on the event stream) ...
  ASSERT_NE(dom.find("<div id=\"metrics\"><table>"), std::string::npos)
      << "no metrics event drawn:\n"
      << dom;
  ASSERT_NE(dom.find("<div class=\"legend\" id=\"legend\"><span>"), std::string::npos)
      << "no scene event drawn:\n"
      << dom;
  // ... no payload ran, no <img> came from the wire ...
  EXPECT_EQ(dom.find("<body data-xss"), std::string::npos) << dom;
  EXPECT_NE(dom.find("<body>"), std::string::npos) << dom;
  EXPECT_EQ(dom.find("<img"), std::string::npos) << dom;
  // ... and the names are shown as text.
  EXPECT_NE(dom.find("srv&lt;img src=x"), std::string::npos) << dom;
  EXPECT_NE(dom.find("adult&lt;img src=x"), std::string::npos) << dom;
  mon.Stop();
  if (!HasFailure()) std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
