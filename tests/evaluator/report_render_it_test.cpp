// Renders the HTML report in headless Chromium (Debian's `chromium`) and
// checks the screenshot: a PNG of the requested size, far larger than the
// screenshot of a blank page (i.e. the plots drew). Bounded by `timeout`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "eval_test_util.h"
#include "navsafe/evaluator/record_replay.h"
#include "navsafe/evaluator/report.h"
#include "navsafe/evaluator/results_io.h"

namespace navsafe {
namespace eval {
namespace {

std::string TempDir() { return testutil::MakeTempDir("navsafe_eval_render"); }

// Runs chromium headless on `html_path`; returns the PNG bytes ("" on failure).
std::string Screenshot(const std::string& dir, const std::string& html_path,
                       const std::string& png_name) {
  const std::string png = dir + "/" + png_name;
  const std::string cmd =
      "timeout 90 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync "
      "--user-data-dir=" +
      dir + "/profile_" + png_name + " --screenshot=" + png + " --window-size=1200,1600 file://" +
      html_path + " > " + dir + "/chromium_" + png_name + ".log 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << cmd;
  std::string bytes;
  EXPECT_TRUE(ReadTextFile(png, &bytes).ok()) << png;
  return bytes;
}

uint32_t Be32(const std::string& b, size_t at) {
  return (uint32_t(uint8_t(b[at])) << 24) | (uint32_t(uint8_t(b[at + 1])) << 16) |
         (uint32_t(uint8_t(b[at + 2])) << 8) | uint32_t(uint8_t(b[at + 3]));
}

TEST(ReportRender, HeadlessChromiumScreenshotIsNonTrivial) {
  ASSERT_EQ(std::system("command -v chromium > /dev/null 2>&1"), 0)
      << "Debian's chromium is required (scripts/setup.sh installs it)";
  const std::string dir = TempDir();
  auto model = testutil::LoadProfile("table1");
  const std::string rec = dir + "/q.navrec";
  testutil::RecordScenarios(model, testutil::QualitativeScenarioFiles(), 1.0, rec);
  ReportInput in;
  ASSERT_TRUE(LoadTracks(rec, "straight", &in.tracks).ok());
  for (const auto& c : model->classes) in.class_zone_m.emplace_back(c.name, c.static_zone_m);
  std::vector<EpisodeResult> eps;
  ASSERT_TRUE(ReplayRecordFile(rec, ReplayOptions(), &eps, nullptr).ok());
  Aggregator agg;
  for (const auto& e : eps) agg.Add(e);
  in.results.push_back(agg.Compute());

  const std::string html = dir + "/report.html";
  ASSERT_TRUE(WriteTextFile(html, RenderReport(in)).ok());
  const std::string blank = dir + "/blank.html";
  ASSERT_TRUE(WriteTextFile(blank, "<!DOCTYPE html><html><body></body></html>").ok());

  const std::string png = Screenshot(dir, html, "report.png");
  const std::string png_blank = Screenshot(dir, blank, "blank.png");
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(Be32(png, 16), 1200u);  // width
  EXPECT_EQ(Be32(png, 20), 1600u);  // height
  ASSERT_GT(png_blank.size(), 24u);
  // A page of tables and plots compresses far worse than a blank page.
  EXPECT_GT(png.size(), 8 * png_blank.size())
      << "report " << png.size() << " B vs blank " << png_blank.size() << " B";
  std::printf("report PNG: %s/report.png (%zu bytes; blank page %zu bytes)\n", dir.c_str(),
              png.size(), png_blank.size());
  // Keep the PNG and the page for a look; drop the browser profiles.
  std::system(("rm -rf " + dir + "/profile_report.png " + dir + "/profile_blank.png").c_str());
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
