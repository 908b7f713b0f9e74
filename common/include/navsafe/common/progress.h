// Progress of a long run (episodes of a benchmark, steps of a job): the
// count done out of a total, the rate and the time left, on one line.
//
// On a terminal the line is rewritten in place ('\r'); otherwise (a log, a
// pipe) a plain line is written every `plain_fraction` of the total or
// every `plain_interval_s`, whichever comes first, so a log stays short
// and still shows a stalled run. The clock is injected (seconds, any
// origin), so the formatting and the schedule are tested without timing.
//
// Not thread-safe: one reporter per run, updated from one thread.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>

namespace navsafe {

// "45s", "2m03s", "1h02m", "3d04h"; negative or non-finite: "--".
std::string FormatDuration(double seconds);

// "3.21", "12.3", "145": three significant figures at most, never a
// scientific notation.
std::string FormatRate(double per_second);

// The progress line without a prefix:
//   "120 / 500 episodes (24 %), 3.21 episodes/s, ETA 1m58s"
// `elapsed_s` is the time since the run started. With nothing done yet the
// rate and the ETA are unknown ("--"); once done >= total the ETA part
// reads "done in 2m35s". `total` <= 0: no percentage and no ETA. The rate
// is in `rate_unit` per second (empty: `unit`), e.g. unit "episodes of the
// set", rate_unit "episodes".
std::string FormatProgress(int64_t done, int64_t total, double elapsed_s,
                           const std::string& unit = "episodes", const std::string& rate_unit = "");

struct ProgressOptions {
  std::string prefix;             // printed before the counts, e.g. "benchmark: "
  std::string unit = "episodes";  // what is counted
  std::string rate_unit;          // of the rate; empty: `unit`
  int64_t total = 0;              // <= 0: unknown
  bool tty = false;               // rewrite one line ('\r') instead of plain lines
  double tty_interval_s = 0.25;   // a terminal line at most this often
  double plain_interval_s = 10;   // a plain line at least this often
  double plain_fraction = 0.1;    // and at every such fraction of the total
};

class ProgressReporter {
 public:
  // `clock` returns seconds; the run starts at the first call (construction).
  // `out` is not owned and must outlive the reporter.
  ProgressReporter(ProgressOptions opt, std::FILE* out, std::function<double()> clock);
  // Ends a rewritten line left open (a run stopped before Finish).
  ~ProgressReporter();
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  // The count so far and a suffix for the line (e.g. ", 3 rejected"); prints
  // when a line is due. Returns whether it printed.
  bool Update(int64_t done, const std::string& suffix = "");
  // The final line (always printed); on a terminal it ends the rewritten line.
  void Finish(int64_t done, const std::string& suffix = "");

  // Whether `f` is a terminal (isatty), for ProgressOptions::tty.
  static bool IsTerminal(std::FILE* f);
  // Seconds of a monotonic clock, for the constructor's `clock`.
  static double MonotonicSeconds();

 private:
  void Print(double now, int64_t done, const std::string& suffix, bool final_line);

  ProgressOptions opt_;
  std::FILE* out_;
  std::function<double()> clock_;
  double start_s_ = 0;
  double last_print_s_ = 0;
  int64_t step_ = 0;                // plain mode: counts between lines (0: none)
  int64_t next_fraction_done_ = 0;  // plain mode: the next count that prints
  size_t last_width_ = 0;           // terminal mode: to blank a longer old line
  bool line_open_ = false;          // terminal mode: a line without '\n' is shown
};

}  // namespace navsafe
