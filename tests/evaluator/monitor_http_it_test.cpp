// The live monitor over real loopback HTTP: /metrics, the live page, the
// server-sent event stream, and a scrape by Debian's real `prometheus`
// binary, started here on 127.0.0.1 with a temporary config and killed at
// the end. Every wait is bounded.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "navsafe/evaluator/json.h"
#include "navsafe/evaluator/monitor.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

using Clock = std::chrono::steady_clock;

EpisodeResult Ep(uint64_t id, Outcome o) {
  EpisodeResult r;
  r.key = {"srv-a", 0, id};
  r.outcome = o;
  r.complete = true;
  r.dt_s = 0.1;
  r.class_names = {"adult", "child", "elder"};
  r.classes.resize(3);
  r.classes[2].present = true;
  r.classes[2].min_dist_m = 1.25;
  r.classes[2].human_steps_static = 12;
  return r;
}

int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) return -1;
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

// A child process started by this test, killed (by its pid) when it goes out
// of scope.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::string& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      std::vector<char*> args;
      for (const std::string& s : argv) args.push_back(const_cast<char*>(s.c_str()));
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      _exit(127);
    }
  }
  ~Child() { Kill(); }
  bool running() {
    if (pid_ <= 0) return false;
    int st = 0;
    return ::waitpid(pid_, &st, WNOHANG) == 0;
  }
  void Kill() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 50; ++i) {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
};

TEST(MonitorHttp, MetricsPageAndEventStream) {
  MonitorConfig cfg;
  cfg.scene_hz = 20;
  Monitor mon(cfg);
  ASSERT_TRUE(mon.Start().ok());
  ASSERT_GT(mon.port(), 0);
  EXPECT_EQ(mon.url().rfind("http://127.0.0.1:", 0), 0u);
  mon.state().OnEpisodeEnd(Ep(1, Outcome::kSuccess));
  EpisodeInfo info;
  info.class_names = {"adult", "child", "elder"};
  mon.state().OnEpisodeStart({"srv-a", 0, 2}, info);
  WorldSample s;
  s.step = 3;
  mon.state().OnSample({"srv-a", 0, 2}, s);

  httplib::Client cli("127.0.0.1", mon.port());
  cli.set_connection_timeout(5, 0);
  cli.set_read_timeout(5, 0);
  auto r = cli.Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("navsafe_eval_episodes_total{outcome=\"success\"} 1"), std::string::npos);
  EXPECT_NE(r->get_header_value("Content-Type").find("text/plain"), std::string::npos);
  r = cli.Get("/");
  ASSERT_TRUE(r);
  EXPECT_NE(r->body.find("EventSource(\"/events\")"), std::string::npos);

  // The event stream: read until both a scene and a metrics event arrived.
  std::string got;
  httplib::Client sse("127.0.0.1", mon.port());
  sse.set_read_timeout(5, 0);
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  auto res = sse.Get("/events", [&](const char* data, size_t n) {
    got.append(data, n);
    const bool both = got.find("event: scene") != std::string::npos &&
                      got.find("event: metrics") != std::string::npos;
    return !both && Clock::now() < deadline;
  });
  EXPECT_NE(got.find("event: scene\ndata: {"), std::string::npos) << got;
  EXPECT_NE(got.find("event: metrics\ndata: {"), std::string::npos) << got;
  // The scene's data line parses as JSON.
  const size_t p = got.find("event: scene\ndata: ") + 19;
  JsonValue j;
  EXPECT_TRUE(ParseJson(got.substr(p, got.find('\n', p) - p), &j).ok());
  EXPECT_EQ(j.NumberOr("step", -1), 3);
  mon.Stop();
  mon.Stop();  // idempotent
}

// Slow clients (connections that send half a request and then nothing)
// must not make /metrics unreachable: 10 of them used to starve it.
TEST(MonitorHttp, SlowConnectionsDoNotStarveMetrics) {
  MonitorConfig cfg;
  Monitor mon(cfg);
  ASSERT_TRUE(mon.Start().ok());
  std::vector<int> slow;
  for (int k = 0; k < 24; ++k) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(uint16_t(mon.port()));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    const char part[] = "GET /metrics HTTP/1.1\r\nHost: x\r\n";  // no end of headers
    ASSERT_GT(::send(fd, part, sizeof(part) - 1, MSG_NOSIGNAL), 0);
    slow.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  httplib::Client cli("127.0.0.1", mon.port());
  // Well below the server's read timeout (2 s): a starved pool would only
  // answer once the slow connections time out.
  cli.set_connection_timeout(1, 0);
  cli.set_read_timeout(1, 0);
  auto r = cli.Get("/metrics");
  ASSERT_TRUE(r) << "no answer with " << slow.size() << " slow connections open";
  EXPECT_EQ(r->status, 200);
  for (int fd : slow) ::close(fd);
  mon.Stop();
}

TEST(MonitorHttp, RejectsOutOfRangePortAndBusyPort) {
  MonitorConfig cfg;
  cfg.port = 70000;
  Monitor bad(cfg);
  EXPECT_FALSE(bad.Start().ok());
  Monitor a;
  ASSERT_TRUE(a.Start().ok());
  MonitorConfig same;
  same.port = a.port();
  Monitor b(same);
  const Status st = b.Start();
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find(std::to_string(a.port())), std::string::npos);
  // The message names the way out.
  EXPECT_NE(st.message().find("--port 0"), std::string::npos) << st.message();
}

TEST(MonitorHttp, ScrapedByRealPrometheus) {
  ASSERT_EQ(std::system("command -v prometheus > /dev/null 2>&1"), 0)
      << "Debian's prometheus is required (scripts/setup.sh installs it)";
  Monitor mon;
  ASSERT_TRUE(mon.Start().ok());
  for (uint64_t i = 0; i < 3; ++i) mon.state().OnEpisodeEnd(Ep(i, Outcome::kSuccess));
  mon.state().OnEpisodeEnd(Ep(9, Outcome::kCollision));
  mon.state().OnRejected("srv-a", "malformed", 2);

  char tmpl[] = "/tmp/navsafe_eval_prom_XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const int pport = FreePort();
  ASSERT_GT(pport, 0);
  const std::string conf = dir + "/prometheus.yml";
  ASSERT_TRUE(WriteTextFile(conf,
                            "global:\n  scrape_interval: 1s\n  scrape_timeout: 1s\n"
                            "scrape_configs:\n  - job_name: navsafe_eval\n"
                            "    static_configs:\n      - targets: ['127.0.0.1:" +
                                std::to_string(mon.port()) + "']\n")
                  .ok());
  Child prom({"prometheus", "--config.file=" + conf, "--storage.tsdb.path=" + dir + "/data",
              "--web.listen-address=127.0.0.1:" + std::to_string(pport), "--log.level=warn"},
             dir + "/prometheus.log");

  httplib::Client cli("127.0.0.1", pport);
  cli.set_connection_timeout(1, 0);
  cli.set_read_timeout(2, 0);
  // Polls an instant query until it returns `want` (bounded).
  auto wait_for = [&](const std::string& query, const std::string& want, int seconds) {
    const auto deadline = Clock::now() + std::chrono::seconds(seconds);
    std::string last;
    while (Clock::now() < deadline) {
      if (!prom.running()) return std::string("prometheus exited");
      auto r = cli.Get("/api/v1/query", httplib::Params{{"query", query}}, httplib::Headers{});
      if (r && r->status == 200) {
        JsonValue j;
        last = r->body;
        if (ParseJson(r->body, &j).ok()) {
          const JsonValue* data = j.Find("data");
          const JsonValue* result = data ? data->Find("result") : nullptr;
          if (result && result->is_array() && !result->array().empty()) {
            const JsonValue* v = result->array()[0].Find("value");
            if (v && v->is_array() && v->array().size() == 2 && v->array()[1].str() == want)
              return want;
          }
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return "timeout; last answer: " + last;
  };
  EXPECT_EQ(wait_for("up{job=\"navsafe_eval\"}", "1", 45), "1");
  EXPECT_EQ(wait_for("navsafe_eval_episodes_total{outcome=\"success\"}", "3", 15), "3");
  EXPECT_EQ(wait_for("navsafe_eval_success_rate", "0.75", 15), "0.75");
  EXPECT_EQ(wait_for("navsafe_eval_zone_time_seconds{class=\"elder\",convention=\"human_steps\","
                     "zone=\"static\"}",
                     "1.2", 15),
            "1.2");
  EXPECT_EQ(wait_for("navsafe_eval_rejected_samples_total{reason=\"malformed\"}", "2", 15), "2");
  // Live: a new episode shows up in the next scrapes.
  mon.state().OnEpisodeEnd(Ep(10, Outcome::kSuccess));
  EXPECT_EQ(wait_for("navsafe_eval_episodes_total{outcome=\"success\"}", "4", 15), "4");
  prom.Kill();
  mon.Stop();
  std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
