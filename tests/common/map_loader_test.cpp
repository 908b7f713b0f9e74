// LoadRosMap: YAML + PGM parsing, ROS occupancy convention, greedy box
// merging, and every malformed-input path returning a Status.
#include <box2d/box2d.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "navsafe/common/static_world.h"

namespace navsafe {
namespace {

class MapLoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "navsafe_map_loader_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name() + "/";
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    ASSERT_FALSE(ec) << dir_ << ": " << ec.message();
  }
  std::string Write(const std::string& name, const std::string& content) {
    const std::string p = dir_ + name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }
  // Binary PGM from rows of '#' (occupied, 0) and '.' (free, 254).
  std::string PgmP5(const std::vector<std::string>& rows) {
    std::string s = "P5\n# written by the test\n" + std::to_string(rows[0].size()) + " " +
                    std::to_string(rows.size()) + "\n255\n";
    for (const auto& r : rows)
      for (char c : r) s.push_back(c == '#' ? static_cast<char>(0) : static_cast<char>(254));
    return s;
  }
  std::string PgmP2(const std::vector<std::string>& rows) {
    std::string s = "P2\n" + std::to_string(rows[0].size()) + " # width\n" +
                    std::to_string(rows.size()) + "\n# max\n255\n";
    for (const auto& r : rows) {
      for (char c : r) s += (c == '#' ? "0 " : "254 ");
      s += "\n";
    }
    return s;
  }
  static std::string Yaml(const std::string& image, const std::string& extra = "") {
    return "image: " + image +
           "\nresolution: 0.5\norigin: [-1.0, -2.0, 0.0]\nnegate: 0\n"
           "occupied_thresh: 0.65\nfree_thresh: 0.196\n" +
           extra;
  }
  static int PolygonCount(const StaticWorld& w) {
    int n = 0;
    for (const b2Fixture* f = w.box2d()->GetBodyList()->GetFixtureList(); f; f = f->GetNext())
      n += f->GetType() == b2Shape::e_polygon;
    return n;
  }
  // Asserts a failing load with a message containing every `needle`.
  void ExpectError(const std::string& yaml_path, const std::vector<std::string>& needles) {
    StaticWorld w;
    const Status st = LoadRosMap(yaml_path, &w);
    ASSERT_FALSE(st.ok()) << yaml_path;
    std::printf("  rejected: %s\n", st.message().c_str());
    for (const auto& n : needles)
      EXPECT_NE(st.message().find(n), std::string::npos)
          << "message '" << st.message() << "' lacks '" << n << "'";
    EXPECT_TRUE(w.segments().empty()) << "nothing may be added on error";
  }
  std::string dir_;
};

// 10 × 8 cells: a 3×2 block, an L (2 boxes), a single cell.
const std::vector<std::string> kRows = {
    "..........",  // row 0 = top
    "..###.....",  //
    "..###.....",  //
    "..........",  //
    "##........",  //
    "####......",  //
    "........#.",  //
    "..........",  // row 7 = bottom
};

void CheckTestMap(const StaticWorld& w) {
  // res 0.5, origin (-1, -2), h = 8. Block rows 1-2, cols 2-4: x in
  // -1 + [2, 5]·0.5 = [0, 1.5]; y in -2 + [8-1-2, 8-1]·0.5 = [0.5, 1.5].
  EXPECT_TRUE(w.PointInsideSolid({0.75, 1.0}));
  Vec2 dir;
  EXPECT_NEAR(w.NearestObstacle({0.75, 2.0}, &dir), 0.5, 1e-12);  // above its top face
  EXPECT_NEAR(dir.y, 1.0, 1e-12);
  EXPECT_NEAR(w.NearestObstacle({2.0, 1.0}, &dir), 0.5, 1e-12);  // right of x = 1.5
  // Single cell (row 6, col 8): centre origin + (8.5, (8-1-6)+0.5)·0.5.
  EXPECT_TRUE(w.PointInsideSolid({3.25, -1.25}));
  EXPECT_FALSE(w.PointInsideSolid({3.55, -1.25}));
  EXPECT_NEAR(w.NearestObstacle({3.25, -0.5}, &dir), 0.5, 1e-12);
  // L: row 4 cols 0-1 → x [-1, 0], y -2 + [1.5, 2.0]; row 5 cols 0-3.
  EXPECT_TRUE(w.PointInsideSolid({-0.5, -0.25}));
  EXPECT_FALSE(w.PointInsideSolid({0.5, -0.25}));
  EXPECT_TRUE(w.PointInsideSolid({0.5, -0.75}));
  EXPECT_NEAR(w.min_corner().x, -1.0, 1e-12);
  EXPECT_NEAR(w.min_corner().y, -1.5, 1e-12);
  EXPECT_NEAR(w.max_corner().x, 3.5, 1e-12);
  EXPECT_NEAR(w.max_corner().y, 1.5, 1e-12);
}

TEST_F(MapLoaderTest, BinaryPgmMergesIntoFewBoxes) {
  Write("m.pgm", PgmP5(kRows));
  const std::string y = Write("m.yaml", Yaml("m.pgm"));
  StaticWorld w;
  const Status st = LoadRosMap(y, &w);
  ASSERT_TRUE(st.ok()) << st.ToString();
  w.Build();
  EXPECT_EQ(PolygonCount(w), 4);  // 3×2 block, two boxes of the L, one cell
  EXPECT_EQ(w.segments().size(), 16u);
  CheckTestMap(w);
}

TEST_F(MapLoaderTest, AsciiPgmWithCommentsGivesTheSameMap) {
  Write("m.pgm", PgmP2(kRows));
  const std::string y =
      Write("m.yaml", "# a comment line\n" + Yaml("\"m.pgm\"  # quoted, trailing comment",
                                                  "mode: trinary\nunknown_key: 3\n"));
  StaticWorld w;
  const Status st = LoadRosMap(y, &w);
  ASSERT_TRUE(st.ok()) << st.ToString();
  w.Build();
  EXPECT_EQ(PolygonCount(w), 4);
  CheckTestMap(w);
}

TEST_F(MapLoaderTest, AFewBlocksMergeIntoAFewBoxes) {
  // 60 × 40 cells with three filled squares and one 20×3 bar.
  std::vector<std::string> rows(40, std::string(60, '.'));
  auto fill = [&](int r0, int r1, int c0, int c1) {
    for (int r = r0; r < r1; ++r)
      for (int c = c0; c < c1; ++c) rows[r][c] = '#';
  };
  fill(2, 12, 3, 13);
  fill(5, 15, 20, 30);  // overlaps the first square's rows
  fill(25, 35, 40, 50);
  fill(37, 40, 10, 30);
  Write("b.pgm", PgmP5(rows));
  const std::string y = Write("b.yaml", Yaml("b.pgm"));
  StaticWorld w;
  ASSERT_TRUE(LoadRosMap(y, &w).ok());
  w.Build();
  EXPECT_EQ(PolygonCount(w), 4);
}

TEST_F(MapLoaderTest, OccupancyThresholdNegateAndMaxval) {
  // Values 50 (p = 0.80, occupied), 100 (p = 0.61, free), 0, 255.
  std::string pgm = "P5 4 1 255\n";
  pgm += std::string{static_cast<char>(50), static_cast<char>(100), static_cast<char>(0),
                     static_cast<char>(255)};
  Write("t.pgm", pgm);
  {
    StaticWorld w;
    ASSERT_TRUE(LoadRosMap(Write("t.yaml", Yaml("t.pgm")), &w).ok());
    // cells 0 and 2 occupied: centres x = -1 + 0.25 and -1 + 1.25.
    EXPECT_TRUE(w.PointInsideSolid({-0.75, -1.75}));
    EXPECT_FALSE(w.PointInsideSolid({-0.25, -1.75}));
    EXPECT_TRUE(w.PointInsideSolid({0.25, -1.75}));
    EXPECT_FALSE(w.PointInsideSolid({0.75, -1.75}));
  }
  {
    // negate: p = v/255; only 255 (p = 1) is above 0.65.
    StaticWorld w;
    const std::string y =
        Write("n.yaml",
              "image: t.pgm\nresolution: 0.5\norigin: [-1.0, -2.0, 0.0]\nnegate: 1\n"
              "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
    ASSERT_TRUE(LoadRosMap(y, &w).ok());
    EXPECT_EQ(w.segments().size(), 4u);
    EXPECT_TRUE(w.PointInsideSolid({0.75, -1.75}));
  }
  {
    // maxval 15: value 4 → p = 11/15 = 0.73 occupied; 6 → 0.6 free.
    Write("s.pgm", "P2\n2 1\n15\n4 6\n");
    StaticWorld w;
    ASSERT_TRUE(LoadRosMap(Write("s.yaml", Yaml("s.pgm")), &w).ok());
    EXPECT_EQ(w.segments().size(), 4u);
    EXPECT_TRUE(w.PointInsideSolid({-0.75, -1.75}));
  }
}

TEST_F(MapLoaderTest, OriginYawRotatesTheMap) {
  // One occupied cell at the bottom-left (row 1 of 2, col 0), res 0.5: map
  // frame centre (0.25, 0.25); yaw 90° maps it to (-0.25, 0.25) + origin.
  Write("y.pgm", "P2 2 2 255\n254 254\n0 254\n");
  const std::string y =
      Write("y.yaml",
            "image: y.pgm\nresolution: 0.5\norigin:\n  - 1.0\n  - 2.0\n  - 1.5707963267948966\n"
            "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  StaticWorld w;
  const Status st = LoadRosMap(y, &w);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_TRUE(w.PointInsideSolid({0.75, 2.25}));
  EXPECT_NEAR(w.min_corner().x, 0.5, 1e-9);
  EXPECT_NEAR(w.max_corner().x, 1.0, 1e-9);
  EXPECT_NEAR(w.min_corner().y, 2.0, 1e-9);
  EXPECT_NEAR(w.max_corner().y, 2.5, 1e-9);
}

// A checkerboard merges into one box per occupied cell: a large one used
// to exhaust memory and crash inside Box2D. It is refused, by name.
TEST_F(MapLoaderTest, ACheckerboardMapIsRefusedBeforeItExhaustsMemory) {
  const int n = 400;  // 80,000 occupied cells: 80,000 boxes
  std::vector<std::string> rows(n, std::string(n, '.'));
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      if ((r + c) % 2 == 0) rows[r][c] = '#';
  Write("chk.pgm", PgmP5(rows));
  const std::string y = Write("chk.yaml", Yaml("chk.pgm"));
  StaticWorld w;
  const Status st = LoadRosMap(y, &w);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Status::kInvalidArgument);
  EXPECT_NE(st.message().find(y), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("boxes"), std::string::npos) << st.message();
  // A plain room of the same size is fine.
  std::vector<std::string> room(n, std::string(n, '.'));
  room[0] = room[n - 1] = std::string(n, '#');
  for (auto& r : room) r[0] = r[n - 1] = '#';
  Write("room.pgm", PgmP5(room));
  StaticWorld w2;
  EXPECT_TRUE(LoadRosMap(Write("room.yaml", Yaml("room.pgm")), &w2).ok());
}

TEST_F(MapLoaderTest, ErrorsNameTheProblem) {
  Write("ok.pgm", PgmP5(kRows));
  ExpectError(dir_ + "does_not_exist.yaml", {"does_not_exist.yaml", "cannot open"});
  ExpectError(Write("malformed.yaml", "image: ok.pgm\nthis line has no colon\n"),
              {"malformed.yaml:2", "key: value"});
  ExpectError(Write("noimage.yaml",
                    "resolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"),
              {"noimage.yaml", "missing key 'image'"});
  ExpectError(Write("nores.yaml",
                    "image: ok.pgm\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"),
              {"missing key 'resolution'"});
  ExpectError(Write("nan.yaml",
                    "image: ok.pgm\nresolution: nan\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"),
              {"nan.yaml", "resolution", "not finite"});
  ExpectError(Write("badnum.yaml",
                    "image: ok.pgm\nresolution: 0.5m\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"),
              {"resolution", "bad number '0.5m'"});
  ExpectError(Write("negres.yaml",
                    "image: ok.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"),
              {"resolution", "> 0"});
  ExpectError(Write("origin2.yaml",
                    "image: ok.pgm\nresolution: 0.5\norigin: [0, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"),
              {"origin", "3 numbers"});
  ExpectError(Write("originx.yaml",
                    "image: ok.pgm\nresolution: 0.5\norigin: [0, x, 0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"),
              {"origin", "bad number 'x'"});
  ExpectError(Write("thresh.yaml",
                    "image: ok.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\n"
                    "occupied_thresh: 1.5\nfree_thresh: 0.196\n"),
              {"occupied_thresh", "[0, 1]"});
  ExpectError(Write("negate.yaml",
                    Yaml("ok.pgm").replace(Yaml("ok.pgm").find("negate: 0"), 9, "negate: maybe")),
              {"negate", "maybe"});
  ExpectError(Write("mode.yaml", Yaml("ok.pgm", "mode: fancy\n")), {"mode", "fancy"});
  ExpectError(Write("dup.yaml", Yaml("ok.pgm", "resolution: 0.1\n")),
              {"dup.yaml:7", "duplicate key 'resolution'"});
  ExpectError(Write("noimg.yaml", Yaml("missing.pgm")), {"noimg.yaml", "missing.pgm"});

  // PGM problems: each message names the image and the defect.
  std::string truncated = PgmP5(kRows);
  truncated.resize(truncated.size() - 7);
  Write("trunc.pgm", truncated);
  ExpectError(Write("trunc.yaml", Yaml("trunc.pgm")), {"trunc.pgm", "truncated", "73 of 80"});
  Write("trunc2.pgm", "P2\n3 2\n255\n0 0 0 0\n");
  ExpectError(Write("trunc2.yaml", Yaml("trunc2.pgm")), {"trunc2.pgm", "truncated"});
  Write("magic.pgm", "P6\n3 2\n255\n......");
  ExpectError(Write("magic.yaml", Yaml("magic.pgm")), {"magic.pgm", "bad magic 'P6'"});
  Write("png.pgm", "\x89PNG\r\n");
  ExpectError(Write("png.yaml", Yaml("png.pgm")), {"png.pgm", "bad magic"});
  Write("zero.pgm", "P5\n0 5\n255\n");
  ExpectError(Write("zero.yaml", Yaml("zero.pgm")), {"zero.pgm", "zero image size"});
  Write("maxval.pgm", "P5\n2 1\n65535\n\x01\x02\x03\x04");
  ExpectError(Write("maxval.yaml", Yaml("maxval.pgm")), {"maxval.pgm", "maxval 65535"});
  Write("header.pgm", "P5\n12 ");
  ExpectError(Write("header.yaml", Yaml("header.pgm")), {"header.pgm", "header"});
  Write("over.pgm", "P2\n2 1\n15\n4 16\n");
  ExpectError(Write("over.yaml", Yaml("over.pgm")), {"over.pgm", "value 16 > maxval 15"});
  Write("empty.pgm", "");
  ExpectError(Write("empty.yaml", Yaml("empty.pgm")), {"empty.pgm", "bad magic"});
  // An image path that names a directory (a typo like "image: .") or a
  // device: refused by name, never an exception.
  ExpectError(Write("dirimg.yaml", Yaml(".")), {"dirimg.yaml", "is a directory"});
  ExpectError(Write("devimg.yaml", Yaml("/dev/zero")), {"/dev/zero", "not a regular file"});
  ExpectError(dir_, {"is a directory", "map YAML"});
}

// The YAML forms map_server's files take (yaml-cpp): a block list, quoted
// values, trailing comments, a document marker, nested content under a key
// that is not used. All give the same map.
TEST_F(MapLoaderTest, YamlFormsGiveTheSameMap) {
  Write("ok.pgm", PgmP5(kRows));
  const std::vector<std::string> forms = {
      "---\nimage: \"ok.pgm\"  # the grid\nresolution: 0.5\norigin:\n  - -1.0\n  - -2.0\n"
      "  - 0.0\nnegate: 'false'\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
      "{image: ok.pgm, resolution: 0.5, origin: [-1, -2, 0], negate: 0,\n"
      " occupied_thresh: 0.65, free_thresh: 0.196}\n",
      Yaml("ok.pgm", "extra:\n  nested: {a: 1}\n  list: [1, 2]\n"),
  };
  for (size_t i = 0; i < forms.size(); ++i) {
    SCOPED_TRACE(forms[i]);
    StaticWorld w;
    const Status st = LoadRosMap(Write("form" + std::to_string(i) + ".yaml", forms[i]), &w);
    ASSERT_TRUE(st.ok()) << st.ToString();
    w.Build();
    CheckTestMap(w);
  }
}

// What the YAML library finds wrong is reported by file and line; a value of
// the wrong kind names the key and shows the value.
TEST_F(MapLoaderTest, YamlErrorsNameTheLine) {
  Write("ok.pgm", PgmP5(kRows));
  ExpectError(Write("flow.yaml", "image: ok.pgm\nresolution: 0.5\norigin: [0, 0, 0\n"),
              {"flow.yaml:", "expected 'key: value'"});
  ExpectError(Write("list.yaml", "- image: ok.pgm\n- resolution: 0.5\n"),
              {"list.yaml:1", "got a list"});
  ExpectError(Write("scalar_origin.yaml",
                    Yaml("ok.pgm").replace(Yaml("ok.pgm").find("[-1.0, -2.0, 0.0]"), 17, "5")),
              {"origin", "must be a list", "'5'"});
  ExpectError(Write("list_image.yaml", Yaml("[a.pgm, b.pgm]")),
              {"image", "must be a file name", "[a.pgm, b.pgm]"});
  ExpectError(Write("map_res.yaml", Yaml("ok.pgm").replace(Yaml("ok.pgm").find("resolution: 0.5"),
                                                           15, "resolution: {x: 1}")),
              {"resolution", "bad number"});
  ExpectError(Write("empty.yaml", ""), {"empty.yaml", "missing key 'image'"});
  ExpectError(Write("comment_only.yaml", "# nothing here\n"), {"missing key 'image'"});
}

TEST_F(MapLoaderTest, ShippedExampleMapLoads) {
  StaticWorld w;
  const std::string y = std::string(NAVSAFE_SOURCE_DIR) + "/configs/maps/room_blocks.yaml";
  const Status st = LoadRosMap(y, &w);
  ASSERT_TRUE(st.ok()) << st.ToString();
  w.Build();
  // Four walls, a partition in two pieces around its door, three blocks.
  EXPECT_EQ(PolygonCount(w), 9);
  EXPECT_NEAR(w.min_corner().x, 0.0, 1e-9);
  EXPECT_NEAR(w.min_corner().y, 0.0, 1e-9);
  EXPECT_NEAR(w.max_corner().x, 20.0, 1e-9);
  EXPECT_NEAR(w.max_corner().y, 12.0, 1e-9);
  EXPECT_FALSE(w.PointInsideSolid({2.0, 2.0}));
}

}  // namespace
}  // namespace navsafe
