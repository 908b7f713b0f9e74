// The progress line of long runs: its formatting from counts and times, and
// when a reporter writes, with an injected clock (no sleeping, no timing).
#include "navsafe/common/progress.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <limits>
#include <string>

namespace navsafe {
namespace {

TEST(Progress, DurationsReadAsAPersonWouldSayThem) {
  EXPECT_EQ(FormatDuration(0), "0s");
  EXPECT_EQ(FormatDuration(44.6), "45s");
  EXPECT_EQ(FormatDuration(59.4), "59s");
  EXPECT_EQ(FormatDuration(60), "1m00s");
  EXPECT_EQ(FormatDuration(123), "2m03s");
  EXPECT_EQ(FormatDuration(3599), "59m59s");
  EXPECT_EQ(FormatDuration(3720), "1h02m");
  EXPECT_EQ(FormatDuration(86400 + 4 * 3600 + 59), "1d04h");
  EXPECT_EQ(FormatDuration(-1), "--");
  EXPECT_EQ(FormatDuration(std::numeric_limits<double>::infinity()), "--");
  EXPECT_EQ(FormatDuration(std::numeric_limits<double>::quiet_NaN()), "--");
}

TEST(Progress, RatesKeepThreeFiguresAtMost) {
  EXPECT_EQ(FormatRate(3.214), "3.21");
  EXPECT_EQ(FormatRate(0.004), "0.00");
  EXPECT_EQ(FormatRate(12.34), "12.3");
  EXPECT_EQ(FormatRate(99.96), "100");
  EXPECT_EQ(FormatRate(145.4), "145");
  EXPECT_EQ(FormatRate(123456.0), "123456");
  EXPECT_EQ(FormatRate(-1), "--");
}

TEST(Progress, LineHasCountsRateAndEta) {
  // 120 of 500 in 40 s: 3 per second, 380 left -> 126.7 s.
  EXPECT_EQ(FormatProgress(120, 500, 40.0),
            "120 / 500 episodes (24 %), 3.00 episodes/s, ETA 2m07s");
  // Nothing done yet: rate and ETA unknown, not infinite.
  EXPECT_EQ(FormatProgress(0, 500, 12.0), "0 / 500 episodes (0 %), -- episodes/s, ETA --");
  // No time elapsed (a first call): unknown too, no division by zero.
  EXPECT_EQ(FormatProgress(5, 500, 0.0), "5 / 500 episodes (1 %), -- episodes/s, ETA --");
  // 499 of 500 is not 100 %.
  EXPECT_EQ(FormatProgress(499, 500, 499.0), "499 / 500 episodes (99 %), 1.00 episodes/s, ETA 1s");
  EXPECT_EQ(FormatProgress(500, 500, 155.0),
            "500 / 500 episodes (100 %), 3.23 episodes/s, done in 2m35s");
  // More than the total (late duplicates): capped at 100 %, finished.
  EXPECT_EQ(FormatProgress(510, 500, 100.0),
            "510 / 500 episodes (100 %), 5.10 episodes/s, done in 1m40s");
  // An unknown total: the count and the rate only.
  EXPECT_EQ(FormatProgress(30, 0, 10.0, "steps"), "30 steps, 3.00 steps/s");
  EXPECT_EQ(FormatProgress(2, 4, 1.0, "episodes of the set", "episodes"),
            "2 / 4 episodes of the set (50 %), 2.00 episodes/s, ETA 1s");
}

// A reporter writing into a memory stream, on a clock the test moves.
struct Rig {
  char* buf = nullptr;
  size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  double now = 100.0;
  ~Rig() {
    std::fclose(f);
    std::free(buf);
  }
  std::string Text() {
    std::fflush(f);
    return std::string(buf, len);
  }
};

TEST(Progress, PlainLinesEveryTenthOfTheTotalOrEveryInterval) {
  Rig rig;
  ProgressOptions o;
  o.prefix = "bench: ";
  o.total = 50;  // a line every 5 episodes
  o.plain_interval_s = 10;
  {
    ProgressReporter p(o, rig.f, [&rig] { return rig.now; });
    EXPECT_FALSE(p.Update(0));  // nothing to say at the start
    rig.now += 1;
    EXPECT_FALSE(p.Update(4));
    rig.now += 1;
    EXPECT_TRUE(p.Update(5));  // a tenth
    EXPECT_EQ(rig.Text(), "bench: 5 / 50 episodes (10 %), 2.50 episodes/s, ETA 18s\n");
    EXPECT_FALSE(p.Update(6));
    EXPECT_FALSE(p.Update(9));
    // Stalled: a line after the interval all the same, with the suffix.
    rig.now += 10;
    EXPECT_TRUE(p.Update(9, ", 2 rejected"));
    EXPECT_NE(
        rig.Text().find("bench: 9 / 50 episodes (18 %), 0.75 episodes/s, ETA 55s, 2 rejected\n"),
        std::string::npos)
        << rig.Text();
    EXPECT_TRUE(p.Update(10));  // the next tenth, though just printed
    // Jumping several tenths prints once, then waits for the next one.
    EXPECT_TRUE(p.Update(27));
    EXPECT_FALSE(p.Update(29));
    EXPECT_TRUE(p.Update(30));
    rig.now += 3;
    p.Finish(50);
  }
  const std::string t = rig.Text();
  EXPECT_EQ(t.find('\r'), std::string::npos) << t;
  // 6 lines: 5, 9 (interval), 10, 27, 30 and the final one.
  int lines = 0;
  for (char c : t) lines += c == '\n';
  EXPECT_EQ(lines, 6) << t;
  EXPECT_NE(t.find("bench: 50 / 50 episodes (100 %), 3.33 episodes/s, done in 15s\n"),
            std::string::npos)
      << t;
}

TEST(Progress, TerminalRewritesOneLine) {
  Rig rig;
  ProgressOptions o;
  o.total = 1000;
  o.tty = true;
  o.tty_interval_s = 0.25;
  ProgressReporter p(o, rig.f, [&rig] { return rig.now; });
  EXPECT_TRUE(p.Update(0, ", a long suffix"));  // at once on a terminal
  rig.now += 0.1;
  EXPECT_FALSE(p.Update(100));  // too soon
  rig.now += 0.2;
  EXPECT_TRUE(p.Update(150));
  const std::string first = "\r0 / 1000 episodes (0 %), -- episodes/s, ETA --, a long suffix";
  const std::string second = "\r150 / 1000 episodes (15 %), 500 episodes/s, ETA 2s";
  // The shorter second line blanks what is left of the first.
  const std::string pad(first.size() - second.size(), ' ');
  EXPECT_EQ(rig.Text(), first + second + pad) << rig.Text();
  rig.now += 1.7;
  p.Finish(1000);
  EXPECT_EQ(rig.Text(),
            first + second + pad + "\r1000 / 1000 episodes (100 %), 500 episodes/s, done in 2s\n");
}

TEST(Progress, TerminalLineLeftOpenIsEndedOnDestruction) {
  Rig rig;
  ProgressOptions o;
  o.total = 10;
  o.tty = true;
  {
    ProgressReporter p(o, rig.f, [&rig] { return rig.now; });
    p.Update(3);
  }
  const std::string t = rig.Text();
  ASSERT_FALSE(t.empty());
  EXPECT_EQ(t.back(), '\n') << t;
}

}  // namespace
}  // namespace navsafe
