// 2-D LiDAR: 360 beams against static geometry and pedestrian discs.
// The fast caster loops over objects outer and beams inner (vectorisable,
// float); LidarScanBox2D is the reference using b2World::RayCast.
// Thread-safety: Lidar is immutable after construction (its scratch buffers
// live in LidarScratch, one per caller).
#pragma once

#include <vector>

#include "navsafe/common/static_world.h"
#include "navsafe/common/types.h"

namespace navsafe {

struct LidarParams {
  int num_beams = 360;
  double range_max_m = 8.0;
  double first_beam_rad = -1.5707963267948966;  // relative to the heading
  double noise_std_m = 0.0;
  double dropout_prob = 0.0;
};

class Rng;

class Lidar {
 public:
  explicit Lidar(const LidarParams& p);
  const LidarParams& params() const { return p_; }

  // Ranges [m] from the sensor at `origin` with heading `heading_rad` against
  // `world` and the discs in `dynamic_circles` (pedestrians). `out` gets
  // num_beams floats; no return = range_max. Noise/dropout applied when
  // `rng` is non-null and the params ask for it.
  void Scan(const Vec2& origin, double heading_rad, const StaticWorld& world,
            const std::vector<Circle>& dynamic_circles, float* out, Rng* rng = nullptr) const;

 private:
  LidarParams p_;
  std::vector<float> cos_, sin_;  // unit beam directions relative to heading 0
};

// Reference scan with b2World::RayCast (closest hit). Pedestrian discs are
// temporarily added to the Box2D world as static circles and removed.
void LidarScanBox2D(const LidarParams& p, const Vec2& origin, double heading_rad,
                    StaticWorld* world, const std::vector<Circle>& dynamic_circles, float* out);

}  // namespace navsafe
