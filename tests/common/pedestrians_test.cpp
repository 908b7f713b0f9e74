// Social-force pedestrians (SPEC §3): each force against hand-computed
// values, waypoint switching, and behaviour (cruise speed, head-on passing,
// walls are never crossed), plus the no-allocation contract of a step.
#include "navsafe/common/pedestrians.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <vector>

#include "navsafe/common/rng.h"
#include "navsafe/common/static_world.h"

// Counts heap allocations while g_count_allocs is set (the no-allocation
// contract of StepPedestrians).
namespace {
std::atomic<bool> g_count_allocs{false};
std::atomic<long> g_allocs{0};
}  // namespace

// noinline: once inlined, GCC pairs the malloc/free inside with the
// new/delete expressions of callers and warns (-Wmismatched-new-delete).
__attribute__((noinline)) void* operator new(std::size_t n) {
  if (g_count_allocs.load(std::memory_order_relaxed)) g_allocs.fetch_add(1);
  void* p = std::malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace navsafe {
namespace {

constexpr double kPi = 3.14159265358979323846;

config::PedestrianConfig DefaultCfg() {
  config::PedestrianConfig cfg;
  cfg.mutable_social_force();  // all defaults: τ 0.5, λ 2, γ 0.35, n 2, n′ 3, σ 0.8
  return cfg;
}

Human MakeHuman(const Vec2& pos, const Vec2& vel, double speed, double radius) {
  Human h;
  h.pos = pos;
  h.vel = vel;
  h.desired_speed_mps = speed;
  h.radius_m = radius;
  return h;
}

// The social force of SPEC §3 written out again, independently of the code
// under test, from the paper's notation.
Vec2 ReferenceSocial(const Vec2& pi, const Vec2& vi, const Vec2& pj, const Vec2& vj, double lambda,
                     double gamma, double n, double n_prime) {
  const double dx = pj.x - pi.x, dy = pj.y - pi.y;
  const double dist = std::hypot(dx, dy);
  const double ex = dx / dist, ey = dy / dist;
  const double Dx = lambda * (vi.x - vj.x) + ex, Dy = lambda * (vi.y - vj.y) + ey;
  const double Dn = std::hypot(Dx, Dy);
  const double tx = Dx / Dn, ty = Dy / Dn;
  // θ: angle of d̂ minus angle of t, wrapped to (−π, π].
  double theta = std::atan2(ey, ex) - std::atan2(ty, tx);
  while (theta > kPi) theta -= 2 * kPi;
  while (theta <= -kPi) theta += 2 * kPi;
  const double B = gamma * Dn;
  const double fv = -std::exp(-dist / B - std::pow(n_prime * B * theta, 2));
  const double sgn = theta > 0 ? 1.0 : (theta < 0 ? -1.0 : 0.0);
  const double fa = -sgn * std::exp(-dist / B - std::pow(n * B * theta, 2));
  return {fv * tx + fa * (-ty), fv * ty + fa * tx};
}

// ---------------------------------------------------------------- forces

TEST(PedestriansTest, DesiredForceHandComputed) {
  Human h = MakeHuman({1.0, 1.0}, {0.1, -0.2}, 0.6, 0.32);
  h.waypoints = {{4.0, 5.0}};  // ê = (0.6, 0.8)
  const Vec2 f = DesiredForce(h, 0.5);
  EXPECT_NEAR(f.x, (0.6 * 0.6 - 0.1) / 0.5, 1e-12);  // 0.52
  EXPECT_NEAR(f.y, (0.6 * 0.8 + 0.2) / 0.5, 1e-12);  // 1.36
  EXPECT_NEAR(f.x, 0.52, 1e-12);
  EXPECT_NEAR(f.y, 1.36, 1e-12);
  // At the waypoint ê = 0: pure braking −v/τ.
  h.pos = {4.0, 5.0};
  const Vec2 g = DesiredForce(h, 0.5);
  EXPECT_NEAR(g.x, -0.2, 1e-12);
  EXPECT_NEAR(g.y, 0.4, 1e-12);
  // No waypoint: also −v/τ.
  h.waypoints.clear();
  const Vec2 k = DesiredForce(h, 0.25);
  EXPECT_NEAR(k.x, -0.4, 1e-12);
  EXPECT_NEAR(k.y, 0.8, 1e-12);
}

TEST(PedestriansTest, SocialForceVelocityTermAlone) {
  // Collinear: i at the origin walking +x at 0.5, j standing 2 m ahead.
  // d̂ = (1,0), D = 2·(0.5,0) + d̂ = (2,0), t = (1,0), θ = 0 → sideways term
  // is 0 (sign 0); B = 0.7; force = −exp(−2/0.7)·t.
  const config::SocialForceConfig sf;
  const Human i = MakeHuman({0.0, 0.0}, {0.5, 0.0}, 0.6, 0.32);
  const Vec2 f = SocialForce(i, {2.0, 0.0}, {0.0, 0.0}, sf);
  EXPECT_NEAR(f.x, -std::exp(-2.0 / 0.7), 1e-12);
  EXPECT_NEAR(f.x, -0.05743261926796, 1e-12);
  EXPECT_NEAR(f.y, 0.0, 1e-15);
}

TEST(PedestriansTest, SocialForceGeneralConfiguration) {
  // i at (0,0) with v (0.5, 0); j at (2,1) with v (−0.3, 0.2). By hand
  // (python, double): |d| = √5, D = (2.494427191, 0.047213595),
  // |D| = 2.494873972, θ = 0.444722239, B = 0.873205890,
  // velocity amount −0.019881074, angle amount −0.042257633.
  const config::SocialForceConfig sf;
  const Human i = MakeHuman({0.0, 0.0}, {0.5, 0.0}, 0.6, 0.32);
  const Vec2 pj(2.0, 1.0), vj(-0.3, 0.2);
  const Vec2 f = SocialForce(i, pj, vj, sf);
  EXPECT_NEAR(f.x, -0.019077819773273413, 1e-12);
  EXPECT_NEAR(f.y, -0.04262629927374079, 1e-12);
  const Vec2 ref = ReferenceSocial(i.pos, i.vel, pj, vj, 2.0, 0.35, 2.0, 3.0);
  EXPECT_NEAR(f.x, ref.x, 1e-12);
  EXPECT_NEAR(f.y, ref.y, 1e-12);
}

TEST(PedestriansTest, SocialForceEachTermIsolated) {
  // Isolate each term by making the other's angular width huge (its
  // exp(−(n B θ)²) underflows to 0), then compare with the written-out term.
  const Human i = MakeHuman({0.0, 0.0}, {0.5, 0.0}, 0.6, 0.32);
  const Vec2 pj(2.0, 1.0), vj(-0.3, 0.2);
  const double dist = std::sqrt(5.0);
  const double Dx = 2.0 * 0.8 + 2.0 / dist, Dy = 2.0 * -0.2 + 1.0 / dist;
  const double Dn = std::hypot(Dx, Dy);
  const double tx = Dx / Dn, ty = Dy / Dn;
  const double theta = std::atan2(1.0 / dist, 2.0 / dist) - std::atan2(Dy, Dx);
  ASSERT_GT(theta, 0.0);
  const double B = 0.35 * Dn;

  config::SocialForceConfig only_velocity;
  only_velocity.set_n(1e4);
  const Vec2 fv = SocialForce(i, pj, vj, only_velocity);
  const double av = -std::exp(-dist / B - std::pow(3.0 * B * theta, 2));
  EXPECT_NEAR(fv.x, av * tx, 1e-14);
  EXPECT_NEAR(fv.y, av * ty, 1e-14);
  EXPECT_NEAR(av, -0.019881073673909604, 1e-12);

  config::SocialForceConfig only_angle;
  only_angle.set_n_prime(1e4);
  const Vec2 fa = SocialForce(i, pj, vj, only_angle);
  const double aa = -1.0 * std::exp(-dist / B - std::pow(2.0 * B * theta, 2));
  // Sideways along t⊥ = (−t.y, t.x), the left normal.
  EXPECT_NEAR(fa.x, aa * -ty, 1e-14);
  EXPECT_NEAR(fa.y, aa * tx, 1e-14);
  EXPECT_NEAR(aa, -0.04225763252536274, 1e-12);
}

TEST(PedestriansTest, SocialForceMirrorAndAntisymmetry) {
  const config::SocialForceConfig sf;
  const Human i = MakeHuman({0.0, 0.0}, {0.5, 0.0}, 0.6, 0.32);
  // Mirror the configuration in y: θ changes sign, the force mirrors.
  const Vec2 f = SocialForce(i, {2.0, 1.0}, {-0.3, 0.2}, sf);
  const Vec2 m = SocialForce(i, {2.0, -1.0}, {-0.3, -0.2}, sf);
  EXPECT_NEAR(m.x, f.x, 1e-14);
  EXPECT_NEAR(m.y, -f.y, 1e-14);
  // Force of i on j is minus the force of j on i (D_ji = −D_ij).
  const Human j = MakeHuman({2.0, 1.0}, {-0.3, 0.2}, 0.6, 0.32);
  const Vec2 back = SocialForce(j, i.pos, i.vel, sf);
  EXPECT_NEAR(back.x, -f.x, 1e-14);
  EXPECT_NEAR(back.y, -f.y, 1e-14);
}

TEST(PedestriansTest, SocialForceMatchesReferenceEverywhere) {
  // Random configurations against the reference formula (θ from the two
  // polar angles there, from atan2(cross, dot) in the code). Velocities up
  // to ±2 m/s per axis put θ anywhere in (−π, π], including next to ±π. The
  // force is O(1) at most, so an absolute tolerance of 1e-13 means agreement
  // to ~ulp level.
  const config::SocialForceConfig sf;
  Rng rng(7);
  double max_err = 0.0, min_abs_theta_gap = 1e9;
  for (int k = 0; k < 20000; ++k) {
    const Human a = MakeHuman({rng.Uniform(-3, 3), rng.Uniform(-3, 3)},
                              {rng.Uniform(-2, 2), rng.Uniform(-2, 2)}, 0.6, 0.3);
    const Vec2 pb(rng.Uniform(-3, 3), rng.Uniform(-3, 3));
    const Vec2 vb(rng.Uniform(-2, 2), rng.Uniform(-2, 2));
    const Vec2 got = SocialForce(a, pb, vb, sf);
    const Vec2 ref = ReferenceSocial(a.pos, a.vel, pb, vb, 2.0, 0.35, 2.0, 3.0);
    max_err = std::max({max_err, std::fabs(got.x - ref.x), std::fabs(got.y - ref.y)});
    // How close to θ = ±π did the sweep get?
    const Vec2 d = pb - a.pos;
    const Vec2 dh = d * (1.0 / d.Norm());
    const Vec2 D = (a.vel - vb) * 2.0 + dh;
    min_abs_theta_gap =
        std::min(min_abs_theta_gap, kPi - std::fabs(std::atan2(D.Cross(dh), D.Dot(dh))));
  }
  EXPECT_LT(max_err, 1e-13);
  EXPECT_LT(min_abs_theta_gap, 1e-2);
}

TEST(PedestriansTest, SocialForceRangeAndDegenerateCases) {
  const config::SocialForceConfig sf;  // range 10 m
  const Human i = MakeHuman({0.0, 0.0}, {0.0, 0.0}, 0.6, 0.32);
  const Vec2 near = SocialForce(i, {9.9, 0.0}, {0.0, 0.0}, sf);
  EXPECT_LT(near.x, 0.0);  // −exp(−9.9/0.35)·x̂: tiny but present
  EXPECT_NEAR(near.x, -std::exp(-9.9 / 0.35), 1e-25);
  const Vec2 far = SocialForce(i, {10.1, 0.0}, {0.0, 0.0}, sf);
  EXPECT_EQ(far.x, 0.0);
  EXPECT_EQ(far.y, 0.0);
  const Vec2 same = SocialForce(i, {0.0, 0.0}, {1.0, 0.0}, sf);
  EXPECT_EQ(same.x, 0.0);
  EXPECT_EQ(same.y, 0.0);
  // |D| = 0: λ(v_i − v_j) = −d̂ exactly.
  const Vec2 zero_d = SocialForce(i, {1.0, 0.0}, {0.5, 0.0}, sf);
  EXPECT_EQ(zero_d.x, 0.0);
  EXPECT_EQ(zero_d.y, 0.0);
}

TEST(PedestriansTest, ObstacleForceNearWalls) {
  StaticWorld world;
  world.AddArena(10.0, 10.0);
  world.Build();
  const config::SocialForceConfig sf;  // σ = 0.8
  // 1 m from the wall x = 0: exp(−(1 − 0.32)/0.8) pointing +x.
  Human h = MakeHuman({1.0, 5.0}, {0.0, 0.0}, 0.6, 0.32);
  Vec2 f = ObstacleForce(h, world, sf);
  EXPECT_NEAR(f.x, std::exp(-0.68 / 0.8), 1e-12);
  EXPECT_NEAR(f.x, 0.42741493194872665, 1e-12);
  EXPECT_NEAR(f.y, 0.0, 1e-12);
  // Near a corner only the nearest wall counts (y = 0 is 2 m away).
  h.pos = {1.0, 2.0};
  f = ObstacleForce(h, world, sf);
  EXPECT_NEAR(f.x, std::exp(-0.68 / 0.8), 1e-12);
  EXPECT_NEAR(f.y, 0.0, 1e-12);
  // 0.5 m below the top wall: pushed −y.
  h.pos = {6.0, 9.5};
  f = ObstacleForce(h, world, sf);
  EXPECT_NEAR(f.x, 0.0, 1e-12);
  EXPECT_NEAR(f.y, -std::exp(-0.18 / 0.8), 1e-12);
  // The fork's σ = 0.2 decays faster.
  config::SocialForceConfig fork;
  fork.set_obstacle_sigma_m(0.2);
  f = ObstacleForce(h, world, fork);
  EXPECT_NEAR(f.y, -std::exp(-0.18 / 0.2), 1e-12);
}

TEST(PedestriansTest, ObstacleForceFromBoxAndCircle) {
  StaticWorld world;
  BoxShape box;
  box.center = {5.0, 5.0};
  box.half_x = 1.0;
  box.half_y = 1.0;
  world.AddBox(box);
  world.AddCircle({{12.0, 5.0}, 0.5});
  world.Build();
  const config::SocialForceConfig sf;
  // 1.5 m right of the box face x = 6.
  Human h = MakeHuman({7.5, 5.0}, {0.0, 0.0}, 0.6, 0.3);
  Vec2 f = ObstacleForce(h, world, sf);
  EXPECT_NEAR(f.x, std::exp(-1.2 / 0.8), 1e-12);
  EXPECT_NEAR(f.y, 0.0, 1e-12);
  // 1 m above the circle's rim: pushed +y.
  h.pos = {12.0, 6.5};
  f = ObstacleForce(h, world, sf);
  EXPECT_NEAR(f.x, 0.0, 1e-12);
  EXPECT_NEAR(f.y, std::exp(-0.7 / 0.8), 1e-12);
  // Diagonal from the box corner (6, 6): direction (1,1)/√2.
  h.pos = {7.0, 7.0};
  f = ObstacleForce(h, world, sf);
  const double a = std::exp(-(std::sqrt(2.0) - 0.3) / 0.8) / std::sqrt(2.0);
  EXPECT_NEAR(f.x, a, 1e-12);
  EXPECT_NEAR(f.y, a, 1e-12);
}

TEST(PedestriansTest, NoGeometryNoObstacleForce) {
  StaticWorld world;
  world.Build();
  const Human h = MakeHuman({1.0, 1.0}, {0.0, 0.0}, 0.6, 0.3);
  const Vec2 f = ObstacleForce(h, world, config::SocialForceConfig());
  EXPECT_EQ(f.x, 0.0);
  EXPECT_EQ(f.y, 0.0);
}

// ------------------------------------------------------------ one step

TEST(PedestriansTest, OneStepIntegratesWeightedForces) {
  // Empty world (no obstacle force); two humans; check v += dt·a and
  // p += dt·v against the forces computed separately.
  StaticWorld world;
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  const auto& sf = cfg.social_force();
  std::vector<Human> hs = {MakeHuman({0.0, 0.0}, {0.5, 0.0}, 0.6, 0.32),
                           MakeHuman({2.0, 1.0}, {-0.3, 0.2}, 0.4, 0.25)};
  hs[0].waypoints = {{10.0, 0.0}};
  hs[1].waypoints = {{-10.0, 1.0}};
  const std::vector<Human> start = hs;
  const double dt = 0.1;
  Rng rng(1);
  StepPedestrians(cfg, world, nullptr, Vec2(), dt, &hs, &rng);
  for (int k = 0; k < 2; ++k) {
    const Human& s = start[k];
    const Human& o = start[1 - k];
    const Vec2 a = DesiredForce(s, 0.5) * 1.0 + SocialForce(s, o.pos, o.vel, sf) * 2.1;
    const Vec2 v = s.vel + a * dt;
    ASSERT_LT(v.Norm(), s.desired_speed_mps * 1.3);  // no clamp in this case
    EXPECT_NEAR(hs[k].vel.x, v.x, 1e-12) << k;
    EXPECT_NEAR(hs[k].vel.y, v.y, 1e-12) << k;
    EXPECT_NEAR(hs[k].pos.x, s.pos.x + v.x * dt, 1e-12) << k;
    EXPECT_NEAR(hs[k].pos.y, s.pos.y + v.y * dt, 1e-12) << k;
  }
  // Human 0 by hand: desired (1.2 − 1.0, 0) = (0.2, 0); social 2.1 ×
  // (−0.019077819773, −0.042626299274) → a = (0.159936578, −0.089515229).
  EXPECT_NEAR(hs[0].vel.x, 0.5 + 0.1 * (0.2 - 2.1 * 0.019077819773273413), 1e-12);
  EXPECT_NEAR(hs[0].vel.y, 0.1 * (-2.1 * 0.04262629927374079), 1e-12);
}

TEST(PedestriansTest, RobotIsANeighbourOnlyWhenGiven) {
  StaticWorld world;
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  const Human h0 = [] {
    Human h = MakeHuman({0.0, 0.0}, {0.5, 0.0}, 0.6, 0.32);
    h.waypoints = {{10.0, 0.0}};
    return h;
  }();
  const Vec2 robot(2.0, 1.0), robot_vel(-0.3, 0.2);
  Rng rng(1);
  std::vector<Human> invisible = {h0}, visible = {h0};
  StepPedestrians(cfg, world, nullptr, robot_vel, 0.1, &invisible, &rng);
  StepPedestrians(cfg, world, &robot, robot_vel, 0.1, &visible, &rng);
  // Invisible robot: desired force only, (0.2, 0).
  EXPECT_NEAR(invisible[0].vel.x, 0.52, 1e-12);
  EXPECT_NEAR(invisible[0].vel.y, 0.0, 1e-12);
  // Visible: plus 2.1 × the social force of the configuration above.
  EXPECT_NEAR(visible[0].vel.x, 0.52 - 0.21 * 0.019077819773273413, 1e-12);
  EXPECT_NEAR(visible[0].vel.y, -0.21 * 0.04262629927374079, 1e-12);
}

TEST(PedestriansTest, SpeedIsClamped) {
  StaticWorld world;
  world.Build();
  config::PedestrianConfig cfg = DefaultCfg();
  std::vector<Human> hs = {MakeHuman({0.0, 0.0}, {3.0, 4.0}, 0.6, 0.32)};
  hs[0].waypoints = {{0.0, 100.0}};
  Rng rng(1);
  StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
  EXPECT_NEAR(hs[0].vel.Norm(), 0.6 * 1.3, 1e-12);
  cfg.mutable_social_force()->set_max_speed_factor(1.0);
  hs[0].vel = {3.0, 4.0};
  StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
  EXPECT_NEAR(hs[0].vel.Norm(), 0.6, 1e-12);
}

TEST(PedestriansTest, UpdateDoesNotDependOnOrder) {
  StaticWorld world;
  world.AddArena(20.0, 20.0);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  Rng init(3);
  std::vector<Human> hs;
  for (int k = 0; k < 12; ++k) {
    Human h = MakeHuman({init.Uniform(3, 17), init.Uniform(3, 17)},
                        {init.Uniform(-0.4, 0.4), init.Uniform(-0.4, 0.4)}, 0.6, 0.3);
    h.waypoints = {{init.Uniform(3, 17), init.Uniform(3, 17)}};
    hs.push_back(h);
  }
  std::vector<Human> rev(hs.rbegin(), hs.rend());
  Rng r1(5), r2(5);
  for (int s = 0; s < 20; ++s) {
    StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &r1);
    StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &rev, &r2);
  }
  for (size_t k = 0; k < hs.size(); ++k) {
    const Human& a = hs[k];
    const Human& b = rev[hs.size() - 1 - k];
    EXPECT_NEAR(a.pos.x, b.pos.x, 1e-9) << k;
    EXPECT_NEAR(a.pos.y, b.pos.y, 1e-9) << k;
  }
}

TEST(PedestriansTest, NonFiniteInputDoesNotCrashOrSpread) {
  StaticWorld world;
  world.AddArena(20.0, 20.0);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Human> hs = {
      MakeHuman({nan, 5.0}, {0.0, 0.0}, 0.6, 0.3),
      MakeHuman({5.0, 5.0}, {0.0, std::numeric_limits<double>::infinity()}, 0.6, 0.3),
      MakeHuman({8.0, 8.0}, {0.1, 0.0}, 0.6, 0.3)};
  hs[0].waypoints = {{10.0, 10.0}};
  hs[1].waypoints = {{10.0, 10.0}};
  hs[2].waypoints = {{10.0, 10.0}};
  hs[2].mode = WaypointMode::kRandom;
  hs[0].waypoint_index = 7;  // out of range: repaired, not read
  Rng rng(1);
  const Vec2 robot(nan, nan);
  for (int s = 0; s < 5; ++s) StepPedestrians(cfg, world, &robot, Vec2(), 0.1, &hs, &rng);
  EXPECT_FALSE(std::isfinite(hs[0].pos.x));
  EXPECT_TRUE(std::isfinite(hs[2].pos.x) && std::isfinite(hs[2].pos.y));
}

// -------------------------------------------------------------- waypoints

TEST(PedestriansTest, LoopOrder) {
  StaticWorld world;
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  const std::vector<Vec2> wps = {{0.0, 0.0}, {5.0, 0.0}, {5.0, 5.0}};
  std::vector<Human> hs = {MakeHuman(wps[0], {0.0, 0.0}, 0.6, 0.3)};
  hs[0].waypoints = wps;
  hs[0].mode = WaypointMode::kLoop;
  Rng rng(1);
  std::vector<int> order;
  for (int k = 0; k < 7; ++k) {
    hs[0].pos = wps[hs[0].waypoint_index] + Vec2(0.1, -0.1);  // inside 0.3 m
    hs[0].vel = {};
    StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
    order.push_back(hs[0].waypoint_index);
  }
  EXPECT_EQ(order, (std::vector<int>{1, 2, 0, 1, 2, 0, 1}));
  // Not reached (0.35 m > 0.3 m): no switch.
  hs[0].pos = wps[hs[0].waypoint_index] + Vec2(0.35, 0.0);
  const int before = hs[0].waypoint_index;
  StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
  EXPECT_EQ(hs[0].waypoint_index, before);
}

TEST(PedestriansTest, YoyoOrder) {
  StaticWorld world;
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  const std::vector<Vec2> wps = {{0.0, 0.0}, {5.0, 0.0}, {5.0, 5.0}, {0.0, 5.0}};
  std::vector<Human> hs = {MakeHuman(wps[0], {0.0, 0.0}, 0.6, 0.3)};
  hs[0].waypoints = wps;
  hs[0].mode = WaypointMode::kYoyo;
  Rng rng(1);
  std::vector<int> order;
  for (int k = 0; k < 9; ++k) {
    hs[0].pos = wps[hs[0].waypoint_index];
    StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
    order.push_back(hs[0].waypoint_index);
  }
  EXPECT_EQ(order, (std::vector<int>{1, 2, 3, 2, 1, 0, 1, 2, 3}));
}

TEST(PedestriansTest, RandomWaypointsAreFreeAndFarApart) {
  StaticWorld world;
  world.AddArena(33.3, 26.05);
  BoxShape box;
  box.center = {16.0, 13.0};
  box.half_x = 3.0;
  box.half_y = 2.0;
  world.AddBox(box);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();  // min sep 8 m
  auto run = [&](uint64_t seed) {
    std::vector<Human> hs = {MakeHuman({5.0, 5.0}, {0.0, 0.0}, 0.6, 0.32)};
    hs[0].waypoints = {{5.0, 5.0}};
    hs[0].mode = WaypointMode::kRandom;
    Rng rng(seed);
    std::vector<Vec2> seen = {hs[0].waypoints[0]};
    for (int k = 0; k < 30; ++k) {
      hs[0].pos = hs[0].waypoints[0];
      hs[0].vel = {};
      StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
      EXPECT_EQ(hs[0].waypoints.size(), 1u);
      EXPECT_EQ(hs[0].waypoint_index, 0);
      seen.push_back(hs[0].waypoints[0]);
    }
    return seen;
  };
  const std::vector<Vec2> a = run(11);
  for (size_t k = 1; k < a.size(); ++k) {
    EXPECT_GE((a[k] - a[k - 1]).Norm(), 8.0) << k;
    Vec2 away;
    EXPECT_GE(world.NearestObstacle(a[k], &away), 0.32) << k;
    EXPECT_FALSE(world.PointInsideSolid(a[k])) << k;
    EXPECT_GT(a[k].x, 0.0);
    EXPECT_LT(a[k].x, 33.3);
    EXPECT_GT(a[k].y, 0.0);
    EXPECT_LT(a[k].y, 26.05);
  }
  // Deterministic for a seed, different for another.
  const std::vector<Vec2> b = run(11), c = run(12);
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].x, b[k].x);
    EXPECT_EQ(a[k].y, b[k].y);
  }
  EXPECT_NE(a[1].x, c[1].x);
}

TEST(PedestriansTest, EmptyWaypointListDrawsOne) {
  StaticWorld world;
  world.AddArena(30.0, 30.0);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  std::vector<Human> hs = {MakeHuman({5.0, 5.0}, {0.0, 0.0}, 0.6, 0.32)};
  Rng rng(4);
  StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
  ASSERT_EQ(hs[0].waypoints.size(), 1u);
  EXPECT_GE((hs[0].waypoints[0] - Vec2(5.0, 5.0)).Norm(), 8.0);
  EXPECT_GT(hs[0].vel.Norm(), 0.0);  // already walking toward it
}

TEST(PedestriansTest, SampleFreePointKeepsMargin) {
  StaticWorld world;
  world.AddArena(10.0, 8.0);
  world.AddCircle({{5.0, 4.0}, 1.0});
  world.Build();
  Rng rng(9);
  for (int k = 0; k < 300; ++k) {
    Vec2 p;
    ASSERT_TRUE(SampleFreePoint(world, 0.5, &rng, &p));
    EXPECT_GE(p.x, 0.5);
    EXPECT_LE(p.x, 9.5);
    EXPECT_GE(p.y, 0.5);
    EXPECT_LE(p.y, 7.5);
    EXPECT_GE((p - Vec2(5.0, 4.0)).Norm(), 1.5);
  }
  // A margin larger than the world: bounded failure, no hang.
  Vec2 p;
  EXPECT_FALSE(SampleFreePoint(world, 6.0, &rng, &p));
  EXPECT_FALSE(SampleFreePoint(world, 0.5, nullptr, &p));
  // No geometry at all: no bounds to sample in.
  StaticWorld empty;
  empty.Build();
  EXPECT_FALSE(SampleFreePoint(empty, 0.5, &rng, &p));
}

// -------------------------------------------------------------- behaviour

struct ClassCase {
  double speed, radius;
};

TEST(PedestriansTest, LoneWalkerReachesWaypointAtClassSpeed) {
  StaticWorld world;
  world.AddArena(33.3, 26.05);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  for (const ClassCase& c : {ClassCase{0.6, 0.32}, ClassCase{0.4, 0.25}, ClassCase{0.1, 0.30}}) {
    std::vector<Human> hs = {MakeHuman({5.0, 13.0}, {0.0, 0.0}, c.speed, c.radius)};
    hs[0].waypoints = {{25.0, 13.0}, {5.0, 13.0}};
    Rng rng(1);
    int steps = 0;
    double max_speed = 0.0;
    const int limit = static_cast<int>(2.0 * 20.0 / c.speed / 0.1);
    while (hs[0].waypoint_index == 0 && steps < limit) {
      StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
      ++steps;
      if (hs[0].pos.x > 10.0 && hs[0].pos.x < 20.0) {
        EXPECT_NEAR(hs[0].vel.Norm(), c.speed, 0.02 * c.speed) << c.speed;
        EXPECT_NEAR(hs[0].pos.y, 13.0, 1e-3);
      }
      max_speed = std::max(max_speed, hs[0].vel.Norm());
    }
    EXPECT_EQ(hs[0].waypoint_index, 1) << "never reached, speed " << c.speed;
    // 19.7 m at v⁰ plus ~τ of acceleration: within 5 %.
    const double expected_steps = (19.7 / c.speed + 0.5) / 0.1;
    EXPECT_NEAR(steps, expected_steps, 0.05 * expected_steps) << c.speed;
    EXPECT_LE(max_speed, c.speed * 1.3 + 1e-12);
  }
}

double MinPairDistance(const std::vector<Human>& hs) { return (hs[0].pos - hs[1].pos).Norm(); }

TEST(PedestriansTest, HeadOnWalkersPassWithoutOverlap) {
  StaticWorld world;
  world.AddArena(33.3, 26.05);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  for (double offset : {0.05, 0.2, -0.1}) {
    std::vector<Human> hs = {MakeHuman({8.0, 13.0}, {0.6, 0.0}, 0.6, 0.32),
                             MakeHuman({26.0, 13.0 + offset}, {-0.6, 0.0}, 0.6, 0.32)};
    hs[0].waypoints = {{26.0, 13.0}};
    hs[1].waypoints = {{8.0, 13.0 + offset}};
    Rng rng(1);
    double min_d = 1e9;
    for (int s = 0; s < 400; ++s) {
      StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
      min_d = std::min(min_d, MinPairDistance(hs));
    }
    EXPECT_GT(min_d, 0.64) << offset;                     // the two discs never overlap
    EXPECT_GT(hs[0].pos.x, hs[1].pos.x + 5.0) << offset;  // they passed
    EXPECT_GT(hs[0].pos.x, 20.0) << offset;
    EXPECT_LT(hs[1].pos.x, 14.0) << offset;
  }
}

TEST(PedestriansTest, WalkerNeverCrossesAWall) {
  StaticWorld world;
  world.AddArena(10.0, 10.0);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  for (const ClassCase& c : {ClassCase{0.6, 0.32}, ClassCase{0.4, 0.25}, ClassCase{0.1, 0.30}}) {
    // Waypoint beyond the wall x = 10; start fast, 1 m from the wall.
    std::vector<Human> hs = {MakeHuman({8.7, 5.0}, {c.speed * 1.3, 0.0}, c.speed, c.radius),
                             MakeHuman({5.0, 5.0}, {0.0, 0.0}, c.speed, c.radius)};
    hs[0].waypoints = {{12.0, 5.5}};
    hs[1].waypoints = {{5.0, -3.0}};  // beyond the wall y = 0
    Rng rng(1);
    for (int s = 0; s < 3000; ++s) {
      StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
      ASSERT_LT(hs[0].pos.x + c.radius, 10.0) << "step " << s << " speed " << c.speed;
      ASSERT_GT(hs[1].pos.y - c.radius, 0.0) << "step " << s << " speed " << c.speed;
    }
  }
}

TEST(PedestriansTest, WaypointsNextToWallsAreStillReached) {
  // The force balance keeps an adult ~2.0 m and an elder ~3.4 m from a wall
  // (10·exp(−(s − r)/0.8) = v⁰/0.5): waypoints 0.8 m from a wall or in a
  // corner are switched at the balance point instead of freezing the walker.
  StaticWorld world;
  world.AddArena(33.3, 26.05);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  for (const ClassCase& c : {ClassCase{0.6, 0.32}, ClassCase{0.4, 0.25}, ClassCase{0.1, 0.30}}) {
    std::vector<Human> hs = {MakeHuman({8.0, 13.0}, {0.0, 0.0}, c.speed, c.radius)};
    hs[0].waypoints = {{0.8, 13.0}, {0.8, 0.8}, {16.0, 0.8}, {16.0, 13.0}};
    Rng rng(1);
    std::vector<int> visited;
    const int limit = static_cast<int>(4.0 * 60.0 / c.speed / 0.1);
    for (int s = 0; s < limit && visited.size() < 5; ++s) {
      const int before = hs[0].waypoint_index;
      StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
      if (hs[0].waypoint_index != before) visited.push_back(hs[0].waypoint_index);
      ASSERT_GT(hs[0].pos.x - c.radius, 0.0);
      ASSERT_GT(hs[0].pos.y - c.radius, 0.0);
    }
    EXPECT_EQ(visited, (std::vector<int>{1, 2, 3, 0, 1})) << c.speed;
  }
  // A free waypoint keeps the plain radius: 0.35 m short of it is not enough.
  std::vector<Human> hs = {MakeHuman({15.65, 13.0}, {0.0, 0.0}, 0.1, 0.3)};
  hs[0].waypoints = {{16.0, 13.0}, {20.0, 13.0}};
  Rng rng(1);
  StepPedestrians(cfg, world, nullptr, Vec2(), 0.1, &hs, &rng);
  EXPECT_EQ(hs[0].waypoint_index, 0);
}

TEST(PedestriansTest, StepAllocatesNothing) {
  StaticWorld world;
  world.AddArena(33.3, 26.05);
  world.Build();
  const config::PedestrianConfig cfg = DefaultCfg();
  Rng rng(2);
  std::vector<Human> hs;
  for (int k = 0; k < 30; ++k) {
    Human h = MakeHuman({rng.Uniform(3, 30), rng.Uniform(3, 23)}, {0.0, 0.0}, 0.6, 0.32);
    h.waypoints = {{rng.Uniform(3, 30), rng.Uniform(3, 23)}, {rng.Uniform(3, 30), 5.0}};
    h.mode = static_cast<WaypointMode>(k % 3);
    hs.push_back(h);
  }
  const Vec2 robot(10.0, 10.0);
  StepPedestrians(cfg, world, &robot, Vec2(0.3, 0.0), 0.1, &hs, &rng);  // warm-up
  g_allocs = 0;
  g_count_allocs = true;
  for (int s = 0; s < 500; ++s) StepPedestrians(cfg, world, &robot, Vec2(0.3, 0.0), 0.1, &hs, &rng);
  g_count_allocs = false;
  EXPECT_EQ(g_allocs.load(), 0);
}

}  // namespace
}  // namespace navsafe
