// Lidar: hand-computed ranges, agreement with the Box2D reference caster on
// several scenes (excluding only geometrically grazing beams), and the
// noise/dropout statistics with a fixed seed.
#include "navsafe/common/lidar.h"

#include <box2d/box2d.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "navsafe/common/rng.h"

namespace navsafe {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

std::vector<float> Scan(const Lidar& l, const Vec2& o, double h, const StaticWorld& w,
                        const std::vector<Circle>& peds = {}, Rng* rng = nullptr) {
  std::vector<float> out(l.params().num_beams, -1.0f);
  l.Scan(o, h, w, peds, out.data(), rng);
  return out;
}

// ---------------------------------------------------------------------------
// Hand-computed ranges. 360 beams, first at −90°: beam k at heading − 90° + k°.

TEST(LidarTest, RobotAtArenaCentre) {
  StaticWorld w;
  w.AddArena(10.0, 8.0);
  w.Build();
  Lidar lidar(LidarParams{});
  const auto r = Scan(lidar, {5.0, 4.0}, 0.0, w);
  EXPECT_NEAR(r[90], 5.0, 1e-5);                         // 0°: wall x = 10
  EXPECT_NEAR(r[180], 4.0, 1e-5);                        // 90°: wall y = 8
  EXPECT_NEAR(r[270], 5.0, 1e-5);                        // 180°: wall x = 0
  EXPECT_NEAR(r[0], 4.0, 1e-5);                          // −90°: wall y = 0
  EXPECT_NEAR(r[135], 4.0 * std::sqrt(2.0), 1e-5);       // 45°: y = 8 at x = 9
  EXPECT_NEAR(r[120], 5.0 / std::cos(30 * kDeg), 1e-5);  // 30°: x = 10 at y = 6.89
  // Heading 90°: beam 90 now points up.
  const auto up = Scan(lidar, {5.0, 4.0}, kPi / 2, w);
  EXPECT_NEAR(up[90], 4.0, 1e-5);
  EXPECT_NEAR(up[180], 5.0, 1e-5);  // 180° world: x = 0
  // Short range: the 5 m walls are out of reach.
  LidarParams p;
  p.range_max_m = 4.5;
  const auto short_r = Scan(Lidar(p), {5.0, 4.0}, 0.0, w);
  EXPECT_EQ(short_r[90], 4.5f);
  EXPECT_NEAR(short_r[180], 4.0, 1e-5);
  // First beam at the heading.
  p = LidarParams{};
  p.first_beam_rad = 0.0;
  const auto front = Scan(Lidar(p), {5.0, 4.0}, 0.0, w);
  EXPECT_NEAR(front[0], 5.0, 1e-5);
  EXPECT_NEAR(front[90], 4.0, 1e-5);
}

TEST(LidarTest, CircleStraightAhead) {
  StaticWorld w;
  w.AddArena(10.0, 8.0);
  w.Build();
  Lidar lidar(LidarParams{});
  const std::vector<Circle> peds = {{{5.0, 4.0}, 0.5}};
  const auto r = Scan(lidar, {2.0, 4.0}, 0.0, w, peds);
  EXPECT_NEAR(r[90], 2.5, 1e-5);
  // 5°: near root of |t·d − c|² = r², with b = 3 cos 5°.
  const double b = 3.0 * std::cos(5 * kDeg);
  EXPECT_NEAR(r[95], b - std::sqrt(b * b - (9.0 - 0.25)), 1e-5);
  EXPECT_NEAR(r[85], r[95], 1e-5);  // symmetric
  // 20°: misses the disc (3 sin 20° = 1.03 > 0.5); the x = 10 wall is at
  // 8/cos 20° = 8.5 m > range_max.
  EXPECT_EQ(r[110], 8.0f);
  // The same disc as static geometry gives the same ranges.
  StaticWorld w2;
  w2.AddArena(10.0, 8.0);
  w2.AddCircle({{5.0, 4.0}, 0.5});
  w2.Build();
  EXPECT_EQ(Scan(lidar, {2.0, 4.0}, 0.0, w2), r);
  // Behind the robot (heading 180°) the disc is seen by beam 270.
  const auto back = Scan(lidar, {2.0, 4.0}, kPi, w, peds);
  EXPECT_NEAR(back[270], 2.5, 1e-5);
  EXPECT_NEAR(back[90], 2.0, 1e-5);  // wall x = 0
}

TEST(LidarTest, BoxFaceAndRotatedCorner) {
  Lidar lidar(LidarParams{});
  StaticWorld w;
  w.AddBox({{5.0, 4.0}, 0.5, 0.5, 0.0});
  w.Build();
  const auto r = Scan(lidar, {2.0, 4.0}, 0.0, w);
  EXPECT_NEAR(r[90], 2.5, 1e-5);
  EXPECT_NEAR(r[95], 2.5 / std::cos(5 * kDeg), 1e-5);  // face x = 4.5 at y = 4.22
  EXPECT_EQ(r[270], 8.0f);                             // nothing behind
  StaticWorld wr;
  wr.AddBox({{5.0, 4.0}, 0.5, 0.5, kPi / 4});
  wr.Build();
  const auto rr = Scan(lidar, {2.0, 4.0}, 0.0, wr);
  EXPECT_NEAR(rr[90], 3.0 - 0.5 * std::sqrt(2.0), 1e-5);  // corner points at the robot
}

TEST(LidarTest, SensorInsideADiscSeesZero) {
  StaticWorld w;
  w.AddArena(10.0, 8.0);
  w.Build();
  Lidar lidar(LidarParams{});
  const auto r = Scan(lidar, {2.0, 4.0}, 0.3, w, {{{2.1, 4.0}, 0.3}});
  for (float v : r) ASSERT_EQ(v, 0.0f);
}

TEST(LidarTest, BadPoseAndEmptyParams) {
  StaticWorld w;
  w.AddArena(10.0, 8.0);
  w.Build();
  Lidar lidar(LidarParams{});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (float v : Scan(lidar, {nan, 4.0}, 0.0, w)) ASSERT_EQ(v, 8.0f);
  for (float v : Scan(lidar, {2.0, 4.0}, nan, w)) ASSERT_EQ(v, 8.0f);
  LidarParams p;
  p.num_beams = 0;
  Lidar none(p);
  float sentinel = -1.0f;
  none.Scan({2.0, 4.0}, 0.0, w, {}, &sentinel);
  EXPECT_EQ(sentinel, -1.0f);
  // An unbuilt world: the reference reports no returns, no crash.
  StaticWorld unbuilt;
  std::vector<float> out(360);
  LidarScanBox2D(LidarParams{}, {1.0, 1.0}, 0.0, &unbuilt, {}, out.data());
  for (float v : out) ASSERT_EQ(v, 8.0f);
}

// ---------------------------------------------------------------------------
// Agreement with b2World::RayCast.

// A beam grazes when it passes within eps of a circle's tangent or of a
// segment end point within range: there the two float casters may disagree
// about hit / miss, legitimately.
bool Grazes(const Vec2& o, double angle, double range_max, const StaticWorld& w,
            const std::vector<Circle>& peds, double eps = 1e-3) {
  const Vec2 d(std::cos(angle), std::sin(angle));
  auto near_point = [&](const Vec2& p) {
    const Vec2 v = p - o;
    const double along = v.Dot(d);
    return along > -eps && along < range_max + eps && std::abs(d.Cross(v)) < eps;
  };
  for (const Segment& s : w.segments())
    if (near_point(s.a) || near_point(s.b)) return true;
  auto tangent = [&](const Circle& c) {
    const Vec2 v = c.c - o;
    const double along = v.Dot(d);
    return along > -eps && along < range_max + c.r + eps &&
           std::abs(std::abs(d.Cross(v)) - c.r) < eps;
  };
  for (const Circle& c : w.circles())
    if (tangent(c)) return true;
  for (const Circle& c : peds)
    if (tangent(c)) return true;
  return false;
}

struct AgreementStats {
  long beams = 0, excluded = 0, hits = 0;
  double max_diff = 0.0;
};

// Compares both casters at `poses` random free poses inside [lo, hi].
AgreementStats CompareWithBox2D(StaticWorld* w, const std::vector<Circle>& peds, const Vec2& lo,
                                const Vec2& hi, int poses, uint64_t seed) {
  const LidarParams p;
  Lidar lidar(p);
  Rng rng(seed);
  AgreementStats st;
  std::vector<float> fast(p.num_beams), ref(p.num_beams);
  int done = 0;
  for (int tries = 0; done < poses && tries < 100000; ++tries) {
    const Vec2 o(rng.Uniform(lo.x, hi.x), rng.Uniform(lo.y, hi.y));
    const double h = rng.Uniform(-kPi, kPi);
    if (w->NearestObstacle(o, nullptr) < 0.35 || w->PointInsideSolid(o)) continue;
    bool in_ped = false;
    for (const Circle& c : peds) in_ped = in_ped || (o - c.c).Norm() < c.r + 0.35;
    if (in_ped) continue;
    ++done;
    lidar.Scan(o, h, *w, peds, fast.data());
    LidarScanBox2D(p, o, h, w, peds, ref.data());
    for (int k = 0; k < p.num_beams; ++k) {
      ++st.beams;
      const double a = h + p.first_beam_rad + k * (2.0 * kPi / p.num_beams);
      if (Grazes(o, a, p.range_max_m, *w, peds)) {
        ++st.excluded;
        continue;
      }
      const double diff = std::abs(double(fast[k]) - double(ref[k]));
      st.max_diff = std::max(st.max_diff, diff);
      st.hits += fast[k] < p.range_max_m;
      EXPECT_LE(diff, 1e-3) << "pose (" << o.x << ", " << o.y << ", " << h << ") beam " << k
                            << ": fast " << fast[k] << " box2d " << ref[k];
    }
  }
  EXPECT_EQ(done, poses) << "could not place enough poses";
  std::printf("  %ld beams, %ld hits, %ld excluded as grazing, max |diff| %.3g m\n", st.beams,
              st.hits, st.excluded, st.max_diff);
  EXPECT_LT(st.excluded, st.beams / 200) << "too many grazing exclusions";
  return st;
}

constexpr double kArenaW = 33.3, kArenaH = 26.05;

TEST(LidarBox2DAgreementTest, EmptyArena) {
  StaticWorld w;
  w.AddArena(kArenaW, kArenaH);
  w.Build();
  const auto st = CompareWithBox2D(&w, {}, {0.0, 0.0}, {kArenaW, kArenaH}, 60, 1);
  EXPECT_GT(st.hits, st.beams / 5);
}

TEST(LidarBox2DAgreementTest, TwentyRotatedBoxes) {
  StaticWorld w;
  w.AddArena(kArenaW, kArenaH);
  Rng rng(2);
  for (int i = 0; i < 20; ++i)
    w.AddBox({{rng.Uniform(2.0, kArenaW - 2.0), rng.Uniform(2.0, kArenaH - 2.0)},
              rng.Uniform(0.2, 1.5),
              rng.Uniform(0.2, 1.5),
              rng.Uniform(-kPi, kPi)});
  w.Build();
  const auto st = CompareWithBox2D(&w, {}, {0.0, 0.0}, {kArenaW, kArenaH}, 60, 3);
  EXPECT_GT(st.hits, st.beams / 4);
}

TEST(LidarBox2DAgreementTest, FifteenPedestriansAndStaticCircles) {
  StaticWorld w;
  w.AddArena(kArenaW, kArenaH);
  Rng rng(4);
  for (int i = 0; i < 5; ++i)
    w.AddCircle({{rng.Uniform(2.0, kArenaW - 2.0), rng.Uniform(2.0, kArenaH - 2.0)},
                 rng.Uniform(0.2, 1.0)});
  for (int i = 0; i < 5; ++i)
    w.AddBox({{rng.Uniform(2.0, kArenaW - 2.0), rng.Uniform(2.0, kArenaH - 2.0)},
              0.6,
              0.4,
              rng.Uniform(-kPi, kPi)});
  w.Build();
  const int bodies_before = w.box2d()->GetBodyCount();
  // Crowded: 15 discs of 0.3 m in a 12 × 10 m patch where the poses are.
  std::vector<Circle> peds;
  for (int i = 0; i < 15; ++i)
    peds.push_back({{rng.Uniform(10.0, 22.0), rng.Uniform(8.0, 18.0)}, 0.3});
  const auto st = CompareWithBox2D(&w, peds, {10.0, 8.0}, {22.0, 18.0}, 60, 5);
  EXPECT_GT(st.hits, st.beams / 4);
  // The temporary pedestrian body is gone again.
  EXPECT_EQ(w.box2d()->GetBodyCount(), bodies_before);
}

TEST(LidarBox2DAgreementTest, MapFromPgm) {
  // 24 × 16 m at 0.1 m: border walls, random blocks (cells), written here.
  const int W = 240, H = 160;
  std::vector<uint8_t> img(W * H, 254);
  auto fill = [&](int c0, int c1, int r0, int r1) {
    for (int r = r0; r < r1; ++r)
      for (int c = c0; c < c1; ++c) img[r * W + c] = 0;
  };
  fill(0, W, 0, 3);
  fill(0, W, H - 3, H);
  fill(0, 3, 0, H);
  fill(W - 3, W, 0, H);
  Rng rng(6);
  for (int i = 0; i < 25; ++i) {
    const int c0 = 10 + static_cast<int>(rng.UniformInt(W - 40));
    const int r0 = 10 + static_cast<int>(rng.UniformInt(H - 40));
    fill(c0, c0 + 2 + static_cast<int>(rng.UniformInt(20)), r0,
         r0 + 2 + static_cast<int>(rng.UniformInt(20)));
  }
  const std::string dir = ::testing::TempDir() + "navsafe_lidar_map/";
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir + "m.pgm", std::ios::binary);
    f << "P5\n" << W << " " << H << "\n255\n";
    f.write(reinterpret_cast<const char*>(img.data()), img.size());
  }
  std::ofstream(dir + "m.yaml") << "image: m.pgm\nresolution: 0.1\norigin: [-2.0, -1.0, 0.0]\n"
                                   "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  StaticWorld w;
  const Status s = LoadRosMap(dir + "m.yaml", &w);
  ASSERT_TRUE(s.ok()) << s.ToString();
  w.Build();
  const auto st = CompareWithBox2D(&w, {}, {-2.0, -1.0}, {22.0, 15.0}, 60, 7);
  EXPECT_GT(st.hits, st.beams / 2);
}

// ---------------------------------------------------------------------------
// Noise and dropout (fixed seeds).

class LidarNoiseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    w_.AddArena(10.0, 8.0);  // every beam hits from the centre (corners 6.4 m)
    w_.Build();
    clean_ = Scan(Lidar(LidarParams{}), o_, 0.2, w_);
  }
  StaticWorld w_;
  Vec2 o_{5.0, 4.0};
  std::vector<float> clean_;
};

TEST_F(LidarNoiseTest, GaussianNoiseStatistics) {
  LidarParams p;
  p.noise_std_m = 0.05;
  Lidar lidar(p);
  // No rng: no noise even though the params ask for it.
  EXPECT_EQ(Scan(lidar, o_, 0.2, w_), clean_);
  Rng rng(11);
  double sum = 0.0, sum2 = 0.0;
  long n = 0;
  for (int s = 0; s < 200; ++s) {
    const auto r = Scan(lidar, o_, 0.2, w_, {}, &rng);
    for (size_t k = 0; k < r.size(); ++k) {
      const double e = double(r[k]) - double(clean_[k]);
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // 72,000 samples: the mean's standard error is 0.05/268 = 1.9e-4.
  EXPECT_LT(std::abs(mean), 1e-3);
  EXPECT_NEAR(sd, 0.05, 0.05 * 0.02);
}

TEST_F(LidarNoiseTest, DropoutRate) {
  LidarParams p;
  p.dropout_prob = 0.1;
  Lidar lidar(p);
  Rng rng(12);
  long dropped = 0, n = 0;
  for (int s = 0; s < 200; ++s) {
    const auto r = Scan(lidar, o_, 0.2, w_, {}, &rng);
    for (size_t k = 0; k < r.size(); ++k, ++n) {
      if (r[k] == 8.0f) {
        ++dropped;
      } else {
        ASSERT_EQ(r[k], clean_[k]);  // kept beams are untouched
      }
    }
  }
  // Binomial(72000, 0.1): sd of the rate 0.0011.
  EXPECT_NEAR(double(dropped) / n, 0.1, 0.006);
}

TEST_F(LidarNoiseTest, SeedDeterminismMissesAndClamp) {
  LidarParams p;
  p.noise_std_m = 0.05;
  p.dropout_prob = 0.05;
  Lidar lidar(p);
  Rng a(99), b(99), c(100);
  const auto ra = Scan(lidar, o_, 0.2, w_, {}, &a);
  EXPECT_EQ(ra, Scan(lidar, o_, 0.2, w_, {}, &b));
  EXPECT_NE(ra, Scan(lidar, o_, 0.2, w_, {}, &c));
  // Beams without a return stay at range_max under noise.
  LidarParams ps;
  ps.range_max_m = 4.5;
  ps.noise_std_m = 0.05;
  const auto clean_short = Scan(Lidar(LidarParams{ps.num_beams, 4.5}), o_, 0.2, w_);
  Rng r1(5);
  const auto noisy_short = Scan(Lidar(ps), o_, 0.2, w_, {}, &r1);
  int misses = 0;
  for (size_t k = 0; k < clean_short.size(); ++k) {
    if (clean_short[k] == 4.5f) {
      ++misses;
      EXPECT_EQ(noisy_short[k], 4.5f);
    }
  }
  EXPECT_GT(misses, 50);
  // Huge noise: every range clamped to [0, range_max], both ends reached.
  LidarParams pc;
  pc.range_max_m = 5.0;
  pc.noise_std_m = 4.0;
  Rng r2(6);
  int at0 = 0, atmax = 0;
  for (int s = 0; s < 20; ++s) {
    for (float v : Scan(Lidar(pc), o_, 0.2, w_, {}, &r2)) {
      ASSERT_GE(v, 0.0f);
      ASSERT_LE(v, 5.0f);
      at0 += v == 0.0f;
      atmax += v == 5.0f;
    }
  }
  EXPECT_GT(at0, 0);
  EXPECT_GT(atmax, 0);
}

}  // namespace
}  // namespace navsafe
