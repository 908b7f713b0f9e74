#include "navsafe/common/progress.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

namespace navsafe {

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  const long long t = static_cast<long long>(std::llround(s));
  char buf[48];
  if (t < 60) {
    std::snprintf(buf, sizeof(buf), "%llds", t);
  } else if (t < 3600) {
    std::snprintf(buf, sizeof(buf), "%lldm%02llds", t / 60, t % 60);
  } else if (t < 86400) {
    std::snprintf(buf, sizeof(buf), "%lldh%02lldm", t / 3600, (t % 3600) / 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%lldd%02lldh", t / 86400, (t % 86400) / 3600);
  }
  return buf;
}

std::string FormatRate(double r) {
  if (!std::isfinite(r) || r < 0) return "--";
  char buf[48];
  if (r < 9.995) {
    std::snprintf(buf, sizeof(buf), "%.2f", r);
  } else if (r < 99.95) {
    std::snprintf(buf, sizeof(buf), "%.1f", r);
  } else {
    std::snprintf(buf, sizeof(buf), "%.0f", r);
  }
  return buf;
}

std::string FormatProgress(int64_t done, int64_t total, double elapsed_s, const std::string& unit,
                           const std::string& rate_unit) {
  std::string s = std::to_string(done);
  if (total > 0) s += " / " + std::to_string(total);
  s += " " + unit;
  if (total > 0) {
    // Floor, so 100 % means finished.
    s += " (" + std::to_string(std::min<int64_t>(100, done * 100 / total)) + " %)";
  }
  const bool known = done > 0 && elapsed_s > 0 && std::isfinite(elapsed_s);
  const double rate = known ? double(done) / elapsed_s : 0.0;
  s += ", " + (known ? FormatRate(rate) : std::string("--")) + " " +
       (rate_unit.empty() ? unit : rate_unit) + "/s";
  if (total > 0 && done >= total) {
    s += ", done in " + FormatDuration(elapsed_s);
  } else if (total > 0) {
    s += ", ETA " + (known ? FormatDuration(double(total - done) / rate) : std::string("--"));
  }
  return s;
}

ProgressReporter::ProgressReporter(ProgressOptions opt, std::FILE* out,
                                   std::function<double()> clock)
    : opt_(std::move(opt)), out_(out), clock_(std::move(clock)) {
  start_s_ = clock_();
  if (opt_.total > 0 && opt_.plain_fraction > 0) {
    step_ = std::max<int64_t>(
        1, static_cast<int64_t>(std::ceil(opt_.plain_fraction * double(opt_.total))));
  }
  next_fraction_done_ = step_ > 0 ? step_ : std::numeric_limits<int64_t>::max();
  // A terminal shows the line at once; a log gets its first line after an
  // interval or a fraction (a line at t = 0 says nothing).
  last_print_s_ = opt_.tty ? -std::numeric_limits<double>::infinity() : start_s_;
}

ProgressReporter::~ProgressReporter() {
  if (line_open_) {
    std::fputc('\n', out_);
    std::fflush(out_);
  }
}

bool ProgressReporter::IsTerminal(std::FILE* f) { return f != nullptr && isatty(fileno(f)) == 1; }

double ProgressReporter::MonotonicSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

bool ProgressReporter::Update(int64_t done, const std::string& suffix) {
  const double now = clock_();
  const bool due =
      opt_.tty ? now - last_print_s_ >= opt_.tty_interval_s
               : now - last_print_s_ >= opt_.plain_interval_s || done >= next_fraction_done_;
  if (!due) return false;
  Print(now, done, suffix, false);
  return true;
}

void ProgressReporter::Finish(int64_t done, const std::string& suffix) {
  Print(clock_(), done, suffix, true);
}

void ProgressReporter::Print(double now, int64_t done, const std::string& suffix, bool final_line) {
  last_print_s_ = now;
  // The next multiple of the step above `done`.
  if (step_ > 0) next_fraction_done_ = (done / step_ + 1) * step_;
  const std::string line =
      opt_.prefix + FormatProgress(done, opt_.total, now - start_s_, opt_.unit, opt_.rate_unit) +
      suffix;
  if (opt_.tty) {
    std::string pad;
    if (line.size() < last_width_) pad.assign(last_width_ - line.size(), ' ');
    std::fprintf(out_, "\r%s%s%s", line.c_str(), pad.c_str(), final_line ? "\n" : "");
    last_width_ = line.size();
    line_open_ = !final_line;
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
}

}  // namespace navsafe
