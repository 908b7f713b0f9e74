// The demo's live page as a person sees it: `navsafe demo --watch` (a real
// navsafe-server in real time, the example planner and a real `navsafe-eval
// live`, all started by the launcher on loopback, in a DDS domain and
// partition of this test) serves its page on 127.0.0.1; headless Chromium
// (Debian's `chromium`, driven over the DevTools protocol) takes a screenshot
// once the page has drawn a scene, and the PNG's pixels must show
// the walls (the wall colour along the arena's sides), the people (the class
// colours) and the scan. A second evaluator on the same partition without
// --config is the control: its page has the people but no walls, which is
// what the launcher's page showed before it passed the server's env config.
// Then SIGTERM ends the watch cleanly (exit 0). Every wait is bounded.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "chromium_driver.h"
#include "eval_test_util.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

using Clock = std::chrono::steady_clock;

// ------------------------------------------------------------------ PNG

// An 8-bit RGB image (3 bytes per pixel, rows top to bottom).
struct Image {
  int w = 0, h = 0;
  std::vector<uint8_t> rgb;
  const uint8_t* at(int x, int y) const { return &rgb[(size_t(y) * size_t(w) + size_t(x)) * 3]; }
};

uint32_t Be32(const std::string& b, size_t at) {
  return (uint32_t(uint8_t(b[at])) << 24) | (uint32_t(uint8_t(b[at + 1])) << 16) |
         (uint32_t(uint8_t(b[at + 2])) << 8) | uint32_t(uint8_t(b[at + 3]));
}

int Paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// A non-interlaced 8-bit RGB or RGBA PNG (what Chromium writes), through
// zlib; "" or the reason it cannot be read.
std::string DecodePng(const std::string& b, Image* img) {
  if (b.size() < 33 || b.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) != 0)
    return "not a PNG";
  std::string idat;
  int depth = 0, type = 0, interlace = 0;
  for (size_t p = 8; p + 12 <= b.size();) {
    const uint32_t len = Be32(b, p);
    const std::string kind = b.substr(p + 4, 4);
    if (p + 12 + size_t(len) > b.size()) return "truncated chunk " + kind;
    if (kind == "IHDR") {
      img->w = int(Be32(b, p + 8));
      img->h = int(Be32(b, p + 12));
      depth = uint8_t(b[p + 16]);
      type = uint8_t(b[p + 17]);
      interlace = uint8_t(b[p + 20]);
    } else if (kind == "IDAT") {
      idat.append(b, p + 8, len);
    } else if (kind == "IEND") {
      break;
    }
    p += 12 + size_t(len);
  }
  if (depth != 8 || (type != 2 && type != 6) || interlace != 0)
    return "unsupported PNG (depth " + std::to_string(depth) + ", colour type " +
           std::to_string(type) + ", interlace " + std::to_string(interlace) + ")";
  const int bpp = type == 6 ? 4 : 3;
  const size_t stride = size_t(img->w) * size_t(bpp);
  std::vector<uint8_t> raw((stride + 1) * size_t(img->h));
  uLongf n = uLongf(raw.size());
  if (uncompress(raw.data(), &n, reinterpret_cast<const Bytef*>(idat.data()), uLong(idat.size())) !=
          Z_OK ||
      n != raw.size())
    return "IDAT does not inflate to " + std::to_string(raw.size()) + " bytes";
  std::vector<uint8_t> cur(stride), prev(stride, 0);
  img->rgb.resize(size_t(img->w) * size_t(img->h) * 3);
  for (int y = 0; y < img->h; ++y) {
    const uint8_t* row = &raw[size_t(y) * (stride + 1)];
    const int f = row[0];
    for (size_t i = 0; i < stride; ++i) {
      const int x = row[1 + i], a = i >= size_t(bpp) ? cur[i - bpp] : 0, up = prev[i];
      const int c = i >= size_t(bpp) ? prev[i - bpp] : 0;
      int v = x;
      if (f == 1) v = x + a;
      if (f == 2) v = x + up;
      if (f == 3) v = x + (a + up) / 2;
      if (f == 4) v = x + Paeth(a, up, c);
      if (f > 4) return "bad filter " + std::to_string(f);
      cur[i] = uint8_t(v & 0xff);
    }
    for (int x = 0; x < img->w; ++x)
      for (int k = 0; k < 3; ++k)
        img->rgb[(size_t(y) * size_t(img->w) + size_t(x)) * 3 + size_t(k)] =
            cur[size_t(x) * size_t(bpp) + size_t(k)];
    prev.swap(cur);
  }
  return "";
}

bool Near(const uint8_t* p, int r, int g, int b, int tol) {
  return std::abs(p[0] - r) <= tol && std::abs(p[1] - g) <= tol && std::abs(p[2] - b) <= tol;
}

// What the scene canvas shows, in pixels.
struct Drawn {
  bool found = false;  // the canvas (its #aaa border) was found
  int wall = 0;        // dark grey (#444 walls)
  int people = 0;      // the three class colours
  int classes = 0;     // ... of which at least 30 pixels each
  int scan = 0;        // the scan's end points (rgba(214,39,40,0.7) on white)
};

Drawn Inspect(const Image& img) {
  Drawn d;
  // The canvas: rows and columns with a long run of its border colour.
  int top = -1, bottom = -1;
  for (int y = 0; y < img.h; ++y) {
    int n = 0;
    for (int x = 0; x < img.w; ++x) n += Near(img.at(x, y), 170, 170, 170, 4);
    if (n > 600) {
      if (top < 0) top = y;
      bottom = y;
    }
  }
  if (top < 0 || bottom - top < 500) return d;
  int left = -1, right = -1;
  for (int x = 0; x < img.w; ++x) {
    int n = 0;
    for (int y = top; y <= bottom; ++y) n += Near(img.at(x, y), 170, 170, 170, 4);
    if (n > 500) {
      if (left < 0) left = x;
      right = x;
    }
  }
  if (left < 0 || right - left < 600) return d;
  d.found = true;
  int adult = 0, child = 0, elder = 0;
  for (int y = top + 2; y < bottom - 1; ++y) {
    for (int x = left + 2; x < right - 1; ++x) {
      const uint8_t* p = img.at(x, y);
      const bool grey = std::abs(p[0] - p[1]) <= 6 && std::abs(p[1] - p[2]) <= 6;
      if (grey && p[0] >= 40 && p[0] <= 120) ++d.wall;
      adult += Near(p, 0x94, 0x67, 0xbd, 12);
      child += Near(p, 0xff, 0x7f, 0x0e, 12);
      elder += Near(p, 0x8c, 0x56, 0x4b, 12);
      if (p[0] >= 205 && p[1] >= 80 && p[1] <= 130 && p[2] >= 80 && p[2] <= 130 &&
          std::abs(p[1] - p[2]) <= 12)
        ++d.scan;
    }
  }
  d.people = adult + child + elder;
  d.classes = (adult >= 30) + (child >= 30) + (elder >= 30);
  return d;
}

// ------------------------------------------------------------ processes

// A process of this test (`sh -c CMD`, its own process group), stopped by
// its pid when it goes out of scope.
class Child {
 public:
  Child(const std::string& cmd, const std::string& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      ::setpgid(0, 0);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int in = ::open("/dev/null", O_RDONLY);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      if (in >= 0) ::dup2(in, 0);
      ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  ~Child() { Stop(SIGKILL, 5.0); }
  pid_t pid() const { return pid_; }
  // Sends `sig` and waits up to `wait_s`; the exit code, or -1 if still
  // running (then SIGKILL to its group).
  int Stop(int sig, double wait_s) {
    if (pid_ <= 0) return code_;
    ::kill(pid_, sig);
    const auto until = Clock::now() + std::chrono::duration<double>(wait_s);
    while (Clock::now() < until) {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        code_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return code_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ::kill(-pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    return -1;
  }

 private:
  pid_t pid_ = -1;
  int code_ = -1;
};

int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) return -1;
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// Whether the scene JSON has a non-empty `what`: "humans", "walls", or
// "scan" (its ranges).
bool SceneHas(const std::string& body, const std::string& what) {
  const nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
  if (!j.is_object() || !j.contains(what)) return false;
  const nlohmann::json& v = what == "scan" ? j[what].value("ranges", nlohmann::json()) : j[what];
  return v.is_array() && !v.empty();
}

// Waits until the page at `port` has a scene with people (true), up to 90 s.
bool WaitForScene(int port, std::string* last) {
  httplib::Client cli("127.0.0.1", port);
  cli.set_connection_timeout(2, 0);
  cli.set_read_timeout(2, 0);
  const auto until = Clock::now() + std::chrono::seconds(90);
  while (Clock::now() < until) {
    auto r = cli.Get("/scene.json");
    if (r && r->status == 200) {
      *last = r->body;
      if (SceneHas(r->body, "humans") && SceneHas(r->body, "scan")) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  return false;
}

using ::navsafe::testutil::Chromium;

// The page at `port` once it has drawn a scene (up to 60 s, then 1.5 s more
// of live updates), as a 1200x900 screenshot kept in dir/name.png.
Image Screenshot(const std::string& dir, const std::string& name, int port) {
  const std::string png = dir + "/" + name + ".png";
  Image img;
  Chromium chromium;
  const bool started =
      chromium.Start("http://127.0.0.1:" + std::to_string(port) + "/", dir + "/profile_" + name,
                     dir + "/chromium_" + name + ".log", "--window-size=1200,900");
  EXPECT_TRUE(started) << "cannot drive chromium; see " << dir << "/chromium_" << name << ".log";
  if (!started) return img;
  EXPECT_TRUE(chromium.WaitFor("document.getElementById('scenetext').textContent !== ''", 60.0))
      << "the page drew no scene: "
      << chromium.Eval("document.getElementById('status').textContent");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::string bytes = chromium.ScreenshotPng();
  EXPECT_TRUE(WriteTextFile(png, bytes).ok()) << png;
  const std::string err = DecodePng(bytes, &img);
  EXPECT_EQ(err, "") << png;
  return img;
}

TEST(LauncherLivePage, TheDemosPageDrawsWallsPeopleAndScan) {
  if (std::system("command -v chromium > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  }
  const std::string dir = testutil::MakeTempDir("navsafe_live_render");
  const std::string bin = NAVSAFE_BINARY_DIR;
  const std::string dds = "NAVSAFE_TRANSPORT=loopback NAVSAFE_DOMAIN_ID=" +
                          std::to_string(10 + (::getpid() * 11 + 5) % 200) +
                          " NAVSAFE_PARTITION=live-render-" + std::to_string(::getpid()) + " ";
  const int port = FreePort(), control_port = FreePort();
  ASSERT_GT(port, 0);
  ASSERT_GT(control_port, 0);
  ASSERT_NE(port, control_port);
  Child launcher("env " + dds + bin + "/tools/navsafe demo --watch --planner example --port " +
                     std::to_string(port) + " --out " + dir + "/out",
                 dir + "/launcher.log");
  // The control: the same episodes, no --config (the env config comes from
  // the server).
  Child control("env " + dds + bin + "/evaluator/navsafe-eval live --priority normal --port " +
                    std::to_string(control_port) + " --out-dir " + dir + "/control",
                dir + "/control.log");
  std::string log, scene;
  const bool live = WaitForScene(port, &scene);
  ReadTextFile(dir + "/launcher.log", &log);
  ASSERT_TRUE(live) << "no scene with people and scan on the launcher's page; last: "
                    << scene.substr(0, 400) << "\nlauncher log:\n"
                    << log;
  std::string control_scene;
  ASSERT_TRUE(WaitForScene(control_port, &control_scene)) << control_scene.substr(0, 400);

  const Drawn d = Inspect(Screenshot(dir, "demo", port));
  const Drawn c = Inspect(Screenshot(dir, "control", control_port));
  std::printf("demo page: walls %d px, people %d px (%d classes), scan %d px\n", d.wall, d.people,
              d.classes, d.scan);
  std::printf("control (no --config): walls %d px, people %d px, scan %d px\n", c.wall, c.people,
              c.scan);
  ASSERT_TRUE(d.found) << "no canvas in " << dir << "/demo.png";
  ASSERT_TRUE(c.found) << "no canvas in " << dir << "/control.png";
  // Walls: the arena's four sides, 2 px wide, at least ~1000 px.
  EXPECT_GT(d.wall, 1000) << dir << "/demo.png";
  EXPECT_GE(d.classes, 2) << dir << "/demo.png";
  EXPECT_GT(d.people, 200) << dir << "/demo.png";
  EXPECT_GT(d.scan, 20) << dir << "/demo.png";
  // The control, without --config, takes the env config from the server
  // (issue 26): people and the walls as well. Before, its page had no walls
  // (under 400 px): what the wall count tells apart.
  EXPECT_GT(c.people, 100) << dir << "/control.png";
  EXPECT_GT(c.wall, 1000) << dir << "/control.png";

  // Ctrl-C / SIGTERM ends the watch, leaving nothing running: exit 0.
  EXPECT_EQ(launcher.Stop(SIGTERM, 30.0), 0);
  control.Stop(SIGTERM, 30.0);
  ReadTextFile(dir + "/launcher.log", &log);
  EXPECT_NE(log.find("stays up until Ctrl-C"), std::string::npos) << log;
  EXPECT_NE(log.find("stopped watching"), std::string::npos) << log;
  // Keep the screenshots for a look; drop the browser profiles.
  std::system(("rm -rf " + dir + "/profile_demo " + dir + "/profile_control").c_str());
  std::printf("screenshots: %s/demo.png, %s/control.png\n", dir.c_str(), dir.c_str());
}

// `navsafe demo --wait` (what a terminal gets by default): after the
// benchmark with the shipped policy and the report, the page stays up with
// the policy's recorded episodes replayed at real time, walls and all,
// until SIGTERM, which ends the demo with exit 0.
TEST(LauncherLivePage, TheDemoKeepsItsPageUpAfterTheBenchmarkUntilStopped) {
  const std::string dir = testutil::MakeTempDir("navsafe_demo_wait");
  const std::string bin = NAVSAFE_BINARY_DIR;
  const std::string dds = "NAVSAFE_TRANSPORT=loopback NAVSAFE_DOMAIN_ID=" +
                          std::to_string(10 + (::getpid() * 11 + 9) % 200) +
                          " NAVSAFE_PARTITION=demo-wait-" + std::to_string(::getpid()) + " ";
  const int port = FreePort();
  ASSERT_GT(port, 0);
  Child launcher("env " + dds + bin + "/tools/navsafe demo --episodes 4 --wait --port " +
                     std::to_string(port) + " --out " + dir + "/out",
                 dir + "/launcher.log");
  std::string log;
  const auto until = Clock::now() + std::chrono::seconds(80);
  while (Clock::now() < until && log.find("stays up until Ctrl-C") == std::string::npos) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ReadTextFile(dir + "/launcher.log", &log);
  }
  ASSERT_NE(log.find("stays up until Ctrl-C"), std::string::npos) << log;
  // The benchmark ended and wrote its results before the watch began.
  AggregateResult r;
  ASSERT_TRUE(LoadAggregateJson(dir + "/out/result.json", &r).ok()) << log;
  EXPECT_EQ(r.complete, 4);
  // The replayed episodes reach the page, with the policy env's walls.
  httplib::Client cli("127.0.0.1", port);
  cli.set_read_timeout(2, 0);
  std::string scene;
  const auto scene_until = Clock::now() + std::chrono::seconds(20);
  while (Clock::now() < scene_until) {
    auto res = cli.Get("/scene.json");
    if (res && SceneHas(res->body, "humans") && SceneHas(res->body, "walls")) {
      scene = res->body;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  EXPECT_FALSE(scene.empty()) << "no scene with people and walls on the kept page";
  EXPECT_EQ(launcher.Stop(SIGTERM, 30.0), 0);
  ReadTextFile(dir + "/launcher.log", &log);
  EXPECT_NE(log.find("stopped watching"), std::string::npos) << log;
  if (!HasFailure()) std::system(("rm -rf " + dir).c_str());
}

// On a terminal (a pseudo-terminal from util-linux `script`, as the README's
// `bash scripts/demo.sh` gets one) the demo waits by itself after the
// benchmark, and Ctrl-C (SIGINT to the launcher) ends it with exit 0.
TEST(LauncherLivePage, OnATerminalTheDemoWaitsUntilCtrlC) {
  if (std::system("command -v script > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "util-linux `script` is not installed";
  }
  const std::string dir = testutil::MakeTempDir("navsafe_demo_tty");
  const std::string bin = NAVSAFE_BINARY_DIR;
  const std::string dds = "NAVSAFE_TRANSPORT=loopback NAVSAFE_DOMAIN_ID=" +
                          std::to_string(10 + (::getpid() * 11 + 13) % 200) +
                          " NAVSAFE_PARTITION=demo-tty-" + std::to_string(::getpid()) + " ";
  const int port = FreePort();
  ASSERT_GT(port, 0);
  // `script` runs the launcher on the pty and writes what it shows to the log.
  Child term("env -u CI " + dds + "TERM=dumb script -qefc 'exec " + bin +
                 "/tools/navsafe demo --planner example --episodes 2 --port " +
                 std::to_string(port) + " --out " + dir + "/out' " + dir + "/tty.log",
             dir + "/script.log");
  std::string log;
  const auto until = Clock::now() + std::chrono::seconds(80);
  while (Clock::now() < until && log.find("stays up until Ctrl-C") == std::string::npos) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ReadTextFile(dir + "/tty.log", &log);
  }
  ASSERT_NE(log.find("stays up until Ctrl-C"), std::string::npos) << log;
  EXPECT_EQ(log.find("not a terminal"), std::string::npos) << log;
  // Ctrl-C: SIGINT to the launcher (the child of `script`).
  const std::string pids = dir + "/pids";
  std::system(("pgrep -P " + std::to_string(term.pid()) + " > " + pids).c_str());
  std::string launcher_pid;
  ReadTextFile(pids, &launcher_pid);
  ASSERT_FALSE(launcher_pid.empty()) << "no launcher under script";
  ASSERT_EQ(::kill(std::stoi(launcher_pid), SIGINT), 0);
  // script -e exits with the launcher's code.
  EXPECT_EQ(term.Stop(0, 30.0), 0);
  ReadTextFile(dir + "/tty.log", &log);
  EXPECT_NE(log.find("stopped watching"), std::string::npos) << log;
  if (!HasFailure()) std::system(("rm -rf " + dir).c_str());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
