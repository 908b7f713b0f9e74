// Issue 28 item 6: strings from the wire (server ids, class names) are text
// on the live page, never markup. A real Monitor serves the page and its
// event stream on 127.0.0.1 with a server id and class names that carry
// <img onerror=...> payloads; headless Chromium (Debian's `chromium`) loads
// the page (driven over the DevTools protocol), waits until the page has
// drawn both the scene and the metrics, and reads its DOM. A payload that ran
// would mark <body data-xss=...>; the escaped names must be shown as text.
// Every wait is bounded.
#include <gtest/gtest.h>
#include <httplib.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "chromium_driver.h"
#include "eval_test_util.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

const char* kServer = "srv<img src=x onerror=\"document.body.setAttribute('data-xss','server')\">";
const char* kClass = "adult<img src=x onerror=\"document.body.setAttribute('data-xss','class')\">";

using Clock = std::chrono::steady_clock;

using ::navsafe::testutil::Chromium;

// The page on a real Monitor with payloads in the names; `stream_busy`: the
// monitor's one event stream is taken by another client first, so the page
// gets 503 on /events and must draw by polling /scene.json and
// /metrics.json. `mode` must appear in the page's #status.
void CheckPage(bool stream_busy, const std::string& mode) {
  MonitorConfig cfg;
  cfg.scene_hz = 20;
  cfg.max_event_clients = 1;
  Monitor mon(cfg);
  ASSERT_TRUE(mon.Start().ok());
  // The other client's stream, held until the end of the check.
  std::atomic<bool> stop{false}, streaming{false};
  std::thread holder;
  if (stream_busy) {
    holder = std::thread([&] {
      httplib::Client other("127.0.0.1", mon.port());
      other.set_read_timeout(5, 0);
      other.Get("/events", [&](const char*, size_t) {
        streaming = true;
        return !stop.load();
      });
    });
    const auto until = Clock::now() + std::chrono::seconds(10);
    while (!streaming && Clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  struct Join {
    std::atomic<bool>& stop;
    std::thread& t;
    ~Join() {
      stop = true;
      if (t.joinable()) t.join();
    }
  } join{stop, holder};
  if (stream_busy) {
    ASSERT_TRUE(streaming.load()) << "the other client got no event stream";
  }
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
  // The page draws both events (a busy machine may start Chromium slowly:
  // up to 60 s), then a payload that could run has 1.5 s to do so.
  Chromium chromium;
  ASSERT_TRUE(chromium.Start(mon.url(), dir + "/profile", dir + "/chromium.log"))
      << "cannot drive chromium; see " << dir << "/chromium.log";
  const bool drawn = chromium.WaitFor(
      "document.querySelector('#metrics > table') && document.querySelector('#legend > span')",
      60.0);
  if (drawn) std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const nlohmann::json html = chromium.Eval("document.documentElement.outerHTML");
  ASSERT_TRUE(html.is_string()) << "no DOM from chromium; see " << dir << "/chromium.log";
  const std::string dom = html.get<std::string>();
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
  // ... on the feed it says it uses.
  EXPECT_NE(dom.find("<div id=\"status\">" + mode), std::string::npos) << dom;
  stop = true;
  mon.Stop();
  if (!::testing::Test::HasFailure()) std::system(("rm -rf " + dir).c_str());
}

bool HaveChromium() { return std::system("command -v chromium > /dev/null 2>&1") == 0; }

TEST(LivePageXss, ServerIdsAndClassNamesAreTextNotMarkup) {
  if (!HaveChromium()) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  CheckPage(/*stream_busy=*/false, "live (server-sent events)");
}

// A page whose event stream fails (here: the monitor's stream limit) polls
// the JSON endpoints and draws the same, names still as text.
TEST(LivePageXss, WithoutTheEventStreamThePagePollsAndNamesStayText) {
  if (!HaveChromium()) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  CheckPage(/*stream_busy=*/true, "live (polling");
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
