// The JSON reader (nlohmann-json under navsafe's JsonValue) and the live
// page's JSON (monitor): Python's NaN / Infinity accepted only as values,
// errors at the offset of the caller's text, hostile input refused without
// a crash, every member of the scene and the metrics present.
#include "navsafe/evaluator/json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "navsafe/evaluator/monitor.h"

namespace navsafe {
namespace eval {
namespace {

TEST(JsonReader, NanAndInfinityAreNumbersOnlyOutsideStrings) {
  JsonValue j;
  ASSERT_TRUE(ParseJson("{\"a\": [NaN, Infinity, -Infinity, 1], \"s\": \"NaN\", "
                        "\"t\": \"say \\\"Infinity\\\"\", \"NaN\": 2}",
                        &j)
                  .ok());
  const auto& a = j.Find("a")->array();
  ASSERT_EQ(a.size(), 4u);
  EXPECT_TRUE(std::isnan(a[0].number()));
  EXPECT_TRUE(std::isinf(a[1].number()) && a[1].number() > 0);
  EXPECT_TRUE(std::isinf(a[2].number()) && a[2].number() < 0);
  EXPECT_EQ(a[3].number(), 1.0);
  EXPECT_EQ(j.StringOr("s", ""), "NaN");  // a string stays one
  EXPECT_EQ(j.StringOr("t", ""), "say \"Infinity\"");
  EXPECT_EQ(j.NumberOr("NaN", 0), 2.0);  // so does a key
}

TEST(JsonReader, MembersKeepTheirOrderAndTypes) {
  JsonValue j;
  ASSERT_TRUE(ParseJson("{\"z\": 1, \"a\": true, \"m\": null, \"big\": 18446744073709551615, "
                        "\"neg\": -3, \"f\": 2.5e-3}",
                        &j)
                  .ok());
  ASSERT_EQ(j.object().size(), 6u);
  EXPECT_EQ(j.object()[0].first, "z");
  EXPECT_EQ(j.object()[1].first, "a");
  EXPECT_TRUE(j.BoolOr("a", false));
  EXPECT_TRUE(j.Find("m")->is_null());
  EXPECT_EQ(j.NumberOr("big", 0), 18446744073709551615.0);
  EXPECT_EQ(j.NumberOr("neg", 0), -3.0);
  EXPECT_EQ(j.NumberOr("f", 0), 2.5e-3);
}

TEST(JsonReader, ErrorsNameTheOffsetInTheCallersText) {
  JsonValue j;
  // The bad token is at offset 11 of the text as given, although NaN before
  // it was rewritten for the library.
  Status st = ParseJson("[NaN, 1, 2 x]", &j);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("at offset 11"), std::string::npos) << st.message();
  st = ParseJson("[1, 2 x]", &j);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("at offset 6"), std::string::npos) << st.message();
  EXPECT_FALSE(ParseJson("", &j).ok());
  EXPECT_FALSE(ParseJson("{\"a\": nan}", &j).ok());  // only Python's spelling
  EXPECT_FALSE(ParseJson("\"unterminated", &j).ok());
  // Deep nesting (valid JSON) is refused, not recursed into.
  const std::string deep = std::string(100, '[') + std::string(100, ']');
  st = ParseJson(deep, &j);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("nesting"), std::string::npos) << st.message();
  const std::string ok = std::string(60, '[') + std::string(60, ']');
  EXPECT_TRUE(ParseJson(ok, &j).ok());
}

TEST(MonitorJson, ForeignBytesInANameDoNotBreakThePage) {
  MonitorState m;
  EpisodeInfo info;
  info.class_names = {"adult"};
  const EpisodeKey key{"srv\xff\xfe-1", 0, 1};  // not UTF-8
  m.OnEpisodeStart(key, info);
  WorldSample s;
  s.step = 3;
  s.robot_pos = Vec2(std::nan(""), 1.0);  // NaN: null, not "nan"
  s.scan = {1.23456f, std::numeric_limits<float>::infinity()};
  m.OnSample(key, s);
  JsonValue j;
  const std::string scene = m.SceneJson(nullptr);
  ASSERT_TRUE(ParseJson(scene, &j).ok()) << scene;
  EXPECT_EQ(j.StringOr("server", ""), "srv\xef\xbf\xbd\xef\xbf\xbd-1");  // U+FFFD twice
  EXPECT_TRUE(j.Find("robot")->Find("x")->is_null());
  const auto& ranges = j.Find("scan")->Find("ranges")->array();
  ASSERT_EQ(ranges.size(), 2u);
  EXPECT_EQ(ranges[0].number(), 1.235);  // millimetres
  EXPECT_TRUE(ranges[1].is_null());
  // Every member the page reads.
  for (const char* k : {"server", "env", "episode", "step", "t", "robot", "goal", "classes",
                        "humans", "scan", "walls"}) {
    EXPECT_NE(j.Find(k), nullptr) << k;
  }
  const std::string metrics = m.MetricsJson();
  ASSERT_TRUE(ParseJson(metrics, &j).ok()) << metrics;
  for (const char* k :
       {"complete", "incomplete", "success", "collision", "timeout", "open", "rolling", "servers",
        "rejected", "laser_only", "geometry_only", "classes"}) {
    EXPECT_NE(j.Find(k), nullptr) << k;
  }
  EXPECT_TRUE(j.Find("rolling")->Find("success")->is_null());  // no episode yet
}

}  // namespace
}  // namespace eval
}  // namespace navsafe
