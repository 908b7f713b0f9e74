// Fast 2-D LiDAR and its Box2D reference.
//
// Fast caster, per scan:
//   1. every object (static segment, static circle, pedestrian disc) is moved
//      into the sensor frame (origin 0, heading 0) in double, then to float;
//      beam directions are the precomputed heading-0 unit vectors, so rotating
//      the few object coordinates replaces rotating all beams;
//   2. objects farther than range_max are culled; for the rest the beams that
//      can hit them form an angular interval (a segment subtends < π, a disc
//      2·asin(r/d)), widened by one beam on each side for rounding;
//   3. objects outer, beams inner over contiguous float arrays: an exact
//      ray-segment / ray-circle test per beam, keeping the minimum. The
//      segment loop is branch-free so GCC vectorises it (AVX2 at x86-64-v3);
//      the circle loop is written with AVX intrinsics (see CastCircle).
// The interval only chooses which beams are tested; each tested beam gets the
// exact same arithmetic, so results do not depend on the culling margins.
// Everything is elementwise IEEE float arithmetic (no FMA: -ffp-contract=off),
// so a scan is bit-reproducible on any x86-64-v3 machine.
//
// Conventions: beam k points at heading + first_beam_rad + k·2π/num_beams. No
// return = range_max. A sensor inside a disc (pedestrian or static circle)
// sees 0 on every beam (the sensor is covered; this trips the laser collision
// rule). A sensor inside a box sees the box's inner faces (Box2D's polygon
// cast reports no hit there; the two casters only differ for such poses).
#include "navsafe/common/lidar.h"

#include <box2d/box2d.h>
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>

#include "navsafe/common/rng.h"

namespace navsafe {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kPi = 3.141592653589793;

// atan2 with |error| < 2e-5 rad (polynomial for atan on [0, 1]); only used to
// choose beam intervals, which carry a one-beam margin (~0.017 rad).
double FastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay);
  if (mx == 0.0) return 0.0;
  const double a = std::min(ax, ay) / mx;
  const double s = a * a;
  double r =
      a * (0.9998660 + s * (-0.3302995 + s * (0.1801410 + s * (-0.0851330 + s * 0.0208351))));
  if (ay > ax) r = 0.5 * kPi - r;
  if (x < 0.0) r = kPi - r;
  return y < 0.0 ? -r : r;
}

// Beams [k, k + count) modulo n as at most two contiguous ranges.
struct BeamRanges {
  int lo[2], hi[2];
  int n_ranges = 0;
};

BeamRanges FullRange(int n) {
  BeamRanges r;
  r.lo[0] = 0;
  r.hi[0] = n;
  r.n_ranges = 1;
  return r;
}

// Beams whose angles lie in [u_lo, u_lo + span] (beam-index units, u_lo
// already wrapped to [0, n)), with a one-beam margin on each side.
BeamRanges Interval(double u_lo, double span, int n) {
  if (!(span < 0.5 * n - 3.0)) return FullRange(n);
  int start = static_cast<int>(std::floor(u_lo)) - 1;
  int end = static_cast<int>(std::floor(u_lo + span)) + 3;  // exclusive
  int count = end - start;
  if (count >= n) return FullRange(n);
  if (start < 0) start += n;
  BeamRanges r;
  r.lo[0] = start;
  r.hi[0] = std::min(n, start + count);
  r.n_ranges = 1;
  if (start + count > n) {
    r.lo[1] = 0;
    r.hi[1] = start + count - n;
    r.n_ranges = 2;
  }
  return r;
}

// Sensor-frame transform (double), then float.
struct Frame {
  double ox, oy, c, s;
  void Apply(const Vec2& p, double* x, double* y) const {
    const double dx = p.x - ox, dy = p.y - oy;
    *x = c * dx + s * dy;
    *y = -s * dx + c * dy;
  }
};

// Beam directions and the range buffer.
struct Beams {
  const float* __restrict cs;
  const float* __restrict sn;
  float* __restrict out;
  int n;
  double first_rad, step_rad;  // beam k at first + k·step (sensor frame)
  double range_max;

  // Beam-index coordinate of a sensor-frame direction, wrapped to [0, n).
  double U(double x, double y) const {
    double u = (FastAtan2(y, x) - first_rad) / step_rad;
    u -= n * std::floor(u / n);
    return u;
  }
};

// Ray-segment hits for beams [k0, k1). Segment a + s·e, s in [0, 1]; beam
// t·d. t = (a × e) / (d × e), s = (a × d) / (d × e); d × e = 0 gives ±inf or
// NaN, which fail the comparisons.
void CastSegment(const Beams& bm, int k0, int k1, float ax, float ay, float ex, float ey) {
  const float num_t = ax * ey - ay * ex;
  const float* __restrict cs = bm.cs;
  const float* __restrict sn = bm.sn;
  float* __restrict out = bm.out;
  for (int k = k0; k < k1; ++k) {
    const float den = cs[k] * ey - sn[k] * ex;
    const float inv = 1.0f / den;
    const float t = num_t * inv;
    const float s = (ax * sn[k] - ay * cs[k]) * inv;
    const bool hit = (t >= 0.0f) & (s >= 0.0f) & (s <= 1.0f) & (t < out[k]);
    out[k] = hit ? t : out[k];
  }
}

// Ray-circle hits for beams [k0, k1), sensor outside the circle (q > 0).
// With b = c·d, the near root is t = b − √(b² − q) = q / (b + √(b² − q)),
// the second form has no cancellation for grazing beams.
// GCC does not auto-vectorise sqrtf under the default -fmath-errno (and a
// per-function optimize attribute does not lift it), so the 8-wide body is
// written with AVX intrinsics; it performs exactly the scalar tail's IEEE
// operations (sqrt and division are correctly rounded), so both give
// bit-identical results.
void CastCircle(const Beams& bm, int k0, int k1, float cx, float cy, float q) {
  const float* __restrict cs = bm.cs;
  const float* __restrict sn = bm.sn;
  float* __restrict out = bm.out;
  int k = k0;
#if defined(__AVX__)
  const __m256 vcx = _mm256_set1_ps(cx), vcy = _mm256_set1_ps(cy), vq = _mm256_set1_ps(q);
  const __m256 zero = _mm256_setzero_ps();
  for (; k + 8 <= k1; k += 8) {
    const __m256 c = _mm256_loadu_ps(cs + k), s = _mm256_loadu_ps(sn + k);
    const __m256 o = _mm256_loadu_ps(out + k);
    const __m256 b = _mm256_add_ps(_mm256_mul_ps(vcx, c), _mm256_mul_ps(vcy, s));
    const __m256 disc = _mm256_sub_ps(_mm256_mul_ps(b, b), vq);
    const __m256 root = _mm256_sqrt_ps(_mm256_max_ps(disc, zero));
    const __m256 t = _mm256_div_ps(vq, _mm256_add_ps(b, root));
    const __m256 hit = _mm256_and_ps(
        _mm256_and_ps(_mm256_cmp_ps(disc, zero, _CMP_GE_OQ), _mm256_cmp_ps(b, zero, _CMP_GT_OQ)),
        _mm256_cmp_ps(t, o, _CMP_LT_OQ));
    _mm256_storeu_ps(out + k, _mm256_blendv_ps(o, t, hit));
  }
#endif
  for (; k < k1; ++k) {
    const float b = cx * cs[k] + cy * sn[k];
    const float disc = b * b - q;
    const float root = std::sqrt(disc > 0.0f ? disc : 0.0f);
    const float t = q / (b + root);
    if ((disc >= 0.0f) & (b > 0.0f) & (t < out[k])) out[k] = t;
  }
}

void AddSegment(const Beams& bm, const Frame& fr, const Segment& seg) {
  double ax, ay, bx, by;
  fr.Apply(seg.a, &ax, &ay);
  fr.Apply(seg.b, &bx, &by);
  const double ex = bx - ax, ey = by - ay;
  const double len2 = ex * ex + ey * ey;
  if (!(len2 > 0.0)) return;
  // Closest point to the sensor; cull beyond range_max.
  const double t_close = std::clamp(-(ax * ex + ay * ey) / len2, 0.0, 1.0);
  const double px = ax + t_close * ex, py = ay + t_close * ey;
  const double d2 = px * px + py * py;
  const double rm = bm.range_max;
  if (d2 > rm * rm) return;
  // Part of the segment within range_max (+ margin): only it can be seen.
  const double r_clip = rm * 1.01 + 1e-3;
  const double half = std::sqrt(std::max(0.0, r_clip * r_clip - d2) / len2);
  const double s0 = std::max(0.0, t_close - half), s1 = std::min(1.0, t_close + half);
  BeamRanges br;
  if (d2 < 1e-8) {
    br = FullRange(bm.n);  // passes (almost) through the sensor
  } else {
    const double ua = bm.U(ax + s0 * ex, ay + s0 * ey);
    const double ub = bm.U(ax + s1 * ex, ay + s1 * ey);
    double diff = ub - ua;  // wrap to [-n/2, n/2)
    diff -= bm.n * std::floor(diff / bm.n + 0.5);
    br = diff >= 0.0 ? Interval(ua, diff, bm.n) : Interval(ub, -diff, bm.n);
  }
  for (int i = 0; i < br.n_ranges; ++i)
    CastSegment(bm, br.lo[i], br.hi[i], static_cast<float>(ax), static_cast<float>(ay),
                static_cast<float>(ex), static_cast<float>(ey));
}

void AddCircle(const Beams& bm, const Frame& fr, const Circle& c) {
  if (!(c.r > 0.0)) return;
  double cx, cy;
  fr.Apply(c.c, &cx, &cy);
  const double d2 = cx * cx + cy * cy;
  const double q = d2 - c.r * c.r;
  if (!(q > 0.0)) {
    // Sensor inside (or on) the disc: every beam is covered.
    if (q <= 0.0) std::fill(bm.out, bm.out + bm.n, 0.0f);
    return;
  }
  const double d = std::sqrt(d2);
  if (d - c.r > bm.range_max) return;
  const double half_u = std::asin(std::min(1.0, c.r / d)) / bm.step_rad;
  const double uc = bm.U(cx, cy);
  double lo = uc - half_u;
  lo -= bm.n * std::floor(lo / bm.n);
  const BeamRanges br = Interval(lo, 2.0 * half_u, bm.n);
  for (int i = 0; i < br.n_ranges; ++i)
    CastCircle(bm, br.lo[i], br.hi[i], static_cast<float>(cx), static_cast<float>(cy),
               static_cast<float>(q));
}

bool FiniteVec(const Vec2& v) { return std::isfinite(v.x) && std::isfinite(v.y); }

LidarParams Sanitize(LidarParams p) {
  if (p.num_beams < 0) p.num_beams = 0;
  if (!(std::isfinite(p.range_max_m) && p.range_max_m > 0.0)) p.range_max_m = 8.0;
  if (!std::isfinite(p.first_beam_rad)) p.first_beam_rad = 0.0;
  if (!(std::isfinite(p.noise_std_m) && p.noise_std_m > 0.0)) p.noise_std_m = 0.0;
  if (!(std::isfinite(p.dropout_prob) && p.dropout_prob > 0.0)) p.dropout_prob = 0.0;
  p.dropout_prob = std::min(1.0, p.dropout_prob);
  return p;
}

}  // namespace

Lidar::Lidar(const LidarParams& p) : p_(Sanitize(p)) {
  const int n = p_.num_beams;
  cos_.resize(n);
  sin_.resize(n);
  for (int k = 0; k < n; ++k) {
    const double a = p_.first_beam_rad + k * (kTwoPi / n);
    cos_[k] = static_cast<float>(std::cos(a));
    sin_[k] = static_cast<float>(std::sin(a));
  }
}

void Lidar::Scan(const Vec2& origin, double heading_rad, const StaticWorld& world,
                 const std::vector<Circle>& dynamic_circles, float* out, Rng* rng) const {
  const int n = p_.num_beams;
  if (n == 0) return;
  const float rmax = static_cast<float>(p_.range_max_m);
  std::fill(out, out + n, rmax);
  if (!FiniteVec(origin) || !std::isfinite(heading_rad)) return;

  const Frame fr{origin.x, origin.y, std::cos(heading_rad), std::sin(heading_rad)};
  const Beams bm{cos_.data(), sin_.data(), out, n, p_.first_beam_rad, kTwoPi / n, p_.range_max_m};
  for (const Segment& s : world.segments()) AddSegment(bm, fr, s);
  for (const Circle& c : world.circles()) AddCircle(bm, fr, c);
  for (const Circle& c : dynamic_circles) AddCircle(bm, fr, c);

  // Noise and dropout: a fixed number of draws per beam (one normal when
  // noise is on, then one uniform when dropout is on), hit or not, so the
  // RNG stream does not depend on the scene.
  const bool noise = p_.noise_std_m > 0.0, dropout = p_.dropout_prob > 0.0;
  if (rng == nullptr || !(noise || dropout)) return;
  for (int k = 0; k < n; ++k) {
    double r = out[k];
    if (noise) {
      const double z = rng->Normal();
      if (out[k] < rmax) r += p_.noise_std_m * z;
    }
    if (dropout && rng->Uniform() < p_.dropout_prob) r = rmax;
    out[k] = static_cast<float>(std::clamp(r, 0.0, static_cast<double>(rmax)));
  }
}

namespace {
// Keeps the closest hit: returning the fraction clips the ray to it.
class ClosestHit : public b2RayCastCallback {
 public:
  float ReportFixture(b2Fixture*, const b2Vec2&, const b2Vec2&, float fraction) override {
    if (fraction < best) best = fraction;
    hit = true;
    return fraction;
  }
  float best = 1.0f;
  bool hit = false;
};
}  // namespace

void LidarScanBox2D(const LidarParams& params, const Vec2& origin, double heading_rad,
                    StaticWorld* world, const std::vector<Circle>& dynamic_circles, float* out) {
  const LidarParams p = Sanitize(params);
  const int n = p.num_beams;
  const float rmax = static_cast<float>(p.range_max_m);
  std::fill(out, out + n, rmax);
  b2World* w = world->mutable_box2d();
  if (w == nullptr || n == 0 || !FiniteVec(origin) || !std::isfinite(heading_rad)) return;

  // Pedestrians: one temporary static body with a circle fixture each.
  b2Body* peds = nullptr;
  if (!dynamic_circles.empty()) {
    b2BodyDef bd;
    bd.type = b2_staticBody;
    peds = w->CreateBody(&bd);
    for (const Circle& c : dynamic_circles) {
      if (!(FiniteVec(c.c) && c.r > 0.0 && std::isfinite(c.r))) continue;
      b2CircleShape shape;
      shape.m_p.Set(static_cast<float>(c.c.x), static_cast<float>(c.c.y));
      shape.m_radius = static_cast<float>(c.r);
      peds->CreateFixture(&shape, 0.0f);
    }
  }
  const b2Vec2 p1(static_cast<float>(origin.x), static_cast<float>(origin.y));
  for (int k = 0; k < n; ++k) {
    const double a = heading_rad + p.first_beam_rad + k * (kTwoPi / n);
    const b2Vec2 p2(static_cast<float>(origin.x + p.range_max_m * std::cos(a)),
                    static_cast<float>(origin.y + p.range_max_m * std::sin(a)));
    ClosestHit cb;
    w->RayCast(&cb, p1, p2);
    if (cb.hit) out[k] = std::min(rmax, static_cast<float>(cb.best * p.range_max_m));
  }
  if (peds != nullptr) {
    w->DestroyBody(peds);
    // Box2D queues every new proxy in the broad-phase move buffer until the
    // next Step; destroying a proxy scans that buffer linearly, and it is
    // never emptied without a Step, so repeated scans would slow down
    // quadratically. A zero-length Step only flushes the buffer (static
    // bodies: no contacts, no integration).
    w->Step(0.0f, 0, 0);
  }
}

}  // namespace navsafe
