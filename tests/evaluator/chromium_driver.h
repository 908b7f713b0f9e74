// Headless Chromium for the live-page tests, driven over the DevTools
// protocol on a pipe. Test-only; one instance per page; not thread-safe.
#pragma once

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

namespace navsafe {
namespace testutil {

using ChromiumClock = std::chrono::steady_clock;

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
    const auto until = ChromiumClock::now() + std::chrono::seconds(30);
    while (ChromiumClock::now() < until && session_.empty()) {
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
      const auto until = ChromiumClock::now() + std::chrono::seconds(10);
      int st = 0;
      while (ChromiumClock::now() < until && ::waitpid(pid_, &st, WNOHANG) != pid_)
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
    const auto until = ChromiumClock::now() + std::chrono::duration<double>(timeout_s);
    while (ChromiumClock::now() < until) {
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
    const auto until = ChromiumClock::now() + std::chrono::duration<double>(timeout_s);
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
          int(std::chrono::duration_cast<std::chrono::milliseconds>(until - ChromiumClock::now())
                  .count());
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

}  // namespace testutil
}  // namespace navsafe
