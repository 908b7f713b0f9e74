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

#include "eval_test_util.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

const char* kServer = "srv<img src=x onerror=\"document.body.setAttribute('data-xss','server')\">";
const char* kClass = "adult<img src=x onerror=\"document.body.setAttribute('data-xss','class')\">";

using Clock = std::chrono::steady_clock;

// ------------------------------------------------------ headless Chromium
//
// Headless Chromium driven over the DevTools protocol on a pipe
// (--remote-debugging-pipe: commands on fd 3, replies on fd 4, each message
// ends with '\0'). --dump-dom and --screenshot capture at the page's load
// event, which a page fed by a stream after load reaches before its data:
// this waits, bounded, until the page itself shows what is checked.
class Chromium {
 public:
  // Starts `chromium` on `url`; its output goes to `log`.
  bool Start(const std::string& url, const std::string& profile, const std::string& log,
             const std::string& flags = "") {
    int to_chrome[2], from_chrome[2];
    if (::pipe(to_chrome) != 0 || ::pipe(from_chrome) != 0) return false;
    const std::string cmd =
        "exec chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
        "--disable-background-networking --disable-component-update --disable-sync "
        "--remote-debugging-pipe --user-data-dir=" +
        profile + " " + flags + " " + url + " > " + log + " 2>&1";
    pid_ = ::fork();
    if (pid_ == 0) {
      ::setpgid(0, 0);
      ::dup2(to_chrome[0], 3);
      ::dup2(from_chrome[1], 4);
      for (int fd : {to_chrome[0], to_chrome[1], from_chrome[0], from_chrome[1]})
        if (fd > 4) ::close(fd);
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(to_chrome[0]);
    ::close(from_chrome[1]);
    out_ = to_chrome[1];
    in_ = from_chrome[0];
    if (pid_ < 0) return false;
    // The page's target, then a session on it.
    const auto until = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < until && session_.empty()) {
      nlohmann::json r;
      if (!Call("Target.getTargets", nlohmann::json::object(), &r, 10.0)) return false;
      for (const auto& t : r.value("targetInfos", nlohmann::json::array())) {
        if (t.value("type", "") != "page") continue;
        nlohmann::json a;
        if (!Call("Target.attachToTarget",
                  {{"targetId", t.value("targetId", "")}, {"flatten", true}}, &a, 10.0))
          return false;
        session_ = a.value("sessionId", "");
        break;
      }
      if (session_.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return !session_.empty();
  }

  ~Chromium() {
    if (out_ >= 0) {
      nlohmann::json r;
      Call("Browser.close", nlohmann::json::object(), &r, 5.0, /*browser=*/true);
      ::close(out_);
    }
    if (in_ >= 0) ::close(in_);
    if (pid_ > 0) {
      const auto until = Clock::now() + std::chrono::seconds(10);
      int st = 0;
      while (Clock::now() < until && ::waitpid(pid_, &st, WNOHANG) != pid_)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      ::kill(-pid_, SIGKILL);
      ::waitpid(pid_, &st, WNOHANG);
    }
  }

  // The value of a JavaScript expression in the page (a string, a number,
  // a boolean), or null when it could not be evaluated.
  nlohmann::json Eval(const std::string& expr) {
    nlohmann::json r;
    if (!Call("Runtime.evaluate", {{"expression", expr}, {"returnByValue", true}}, &r, 20.0))
      return nullptr;
    if (r.contains("exceptionDetails")) return nullptr;
    return r["result"].value("value", nlohmann::json());
  }

  // Waits up to `timeout_s` until `expr` is true in the page.
  bool WaitFor(const std::string& expr, double timeout_s) {
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < until) {
      if (Eval("Boolean(" + expr + ")") == true) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return false;
  }

  // A PNG of the page's viewport ("" on failure).
  std::string ScreenshotPng() {
    nlohmann::json r;
    if (!Call("Page.captureScreenshot", {{"format", "png"}}, &r, 30.0)) return "";
    return Base64Decode(r.value("data", ""));
  }

 private:
  // Sends a command and waits (bounded) for its reply; events are skipped.
  bool Call(const std::string& method, const nlohmann::json& params, nlohmann::json* result,
            double timeout_s, bool browser = false) {
    nlohmann::json msg = {{"id", ++id_}, {"method", method}, {"params", params}};
    if (!browser && !session_.empty()) msg["sessionId"] = session_;
    std::string text = msg.dump();
    text.push_back('\0');
    for (size_t at = 0; at < text.size();) {
      const ssize_t n = ::write(out_, text.data() + at, text.size() - at);
      if (n <= 0) return false;
      at += size_t(n);
    }
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (true) {
      const size_t end = buf_.find('\0');
      if (end != std::string::npos) {
        const nlohmann::json reply = nlohmann::json::parse(buf_.substr(0, end), nullptr, false);
        buf_.erase(0, end + 1);
        if (reply.is_object() && reply.value("id", -1) == id_) {
          if (reply.contains("error")) return false;
          *result = reply.value("result", nlohmann::json::object());
          return true;
        }
        continue;
      }
      const int left_ms =
          int(std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count());
      if (left_ms <= 0) return false;
      pollfd p{in_, POLLIN, 0};
      if (::poll(&p, 1, left_ms) <= 0) return false;
      char chunk[65536];
      const ssize_t n = ::read(in_, chunk, sizeof(chunk));
      if (n <= 0) return false;
      buf_.append(chunk, size_t(n));
    }
  }

  static std::string Base64Decode(const std::string& in) {
    std::string out;
    int val = 0, bits = -8;
    for (unsigned char c : in) {
      int d;
      if (c >= 'A' && c <= 'Z')
        d = c - 'A';
      else if (c >= 'a' && c <= 'z')
        d = c - 'a' + 26;
      else if (c >= '0' && c <= '9')
        d = c - '0' + 52;
      else if (c == '+')
        d = 62;
      else if (c == '/')
        d = 63;
      else
        continue;
      val = ((val << 6) | d) & 0xffffff;
      bits += 6;
      if (bits >= 0) {
        out.push_back(char((val >> bits) & 0xff));
        bits -= 8;
      }
    }
    return out;
  }

  pid_t pid_ = -1;
  int out_ = -1, in_ = -1, id_ = 0;
  std::string session_, buf_;
};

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
