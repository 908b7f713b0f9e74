#include "navsafe/common/observation.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace navsafe {

ObsLayout MakeObsLayout(const Model& m) {
  ObsLayout l;
  l.num_beams = m.lidar.num_beams;
  l.max_humans = m.cfg.observation().max_humans();
  l.class_capacity = m.cfg.pedestrians().class_capacity();
  l.human_dim = ObsLayout::kHumanContinuous + l.class_capacity;
  l.scan_offset = 0;
  l.humans_offset = l.num_beams;
  l.mask_offset = l.humans_offset + l.max_humans * l.human_dim;
  l.robot_offset = l.mask_offset + l.max_humans;
  l.size = l.robot_offset + ObsLayout::kRobotDim;
  return l;
}

int32_t ToldClass(const Model& m, const int32_t* class_view, int32_t class_index) {
  if (class_view != nullptr) return class_view[class_index];
  const auto& perm = m.cfg.observation().class_permutation();
  return perm.empty() ? class_index : perm[class_index];
}

void BuildObservation(const Model& m, const ObsLayout& layout, const WorldState& s,
                      const float* scan, const std::vector<HumanDerived>& derived, float* out,
                      int max_steps, const int32_t* class_view, const Vec2* shown_goal) {
  std::memcpy(out + layout.scan_offset, scan, sizeof(float) * layout.num_beams);
  float* humans = out + layout.humans_offset;
  float* mask = out + layout.mask_offset;
  std::memset(humans, 0, sizeof(float) * layout.max_humans * layout.human_dim);
  std::memset(mask, 0, sizeof(float) * layout.max_humans);

  const double ct = std::cos(s.robot.theta_rad), st = std::sin(s.robot.theta_rad);
  const double ra = m.cfg.robot().radius_m();
  const double range = m.cfg.observation().human_range_m();
  const bool dynamic = m.cfg.observation().zone_model() != config::ZONE_STATIC;

  // Nearest humans within range, sorted by distance (ties by index: stable).
  int order[256];
  int n = 0;
  const int nh = std::min<int>(static_cast<int>(s.humans.size()), 256);
  for (int i = 0; i < nh; ++i) {
    if (derived[i].d_ah_m < range) order[n++] = i;
  }
  std::sort(order, order + n, [&](int a, int b) {
    return derived[a].d_ah_m < derived[b].d_ah_m ||
           (derived[a].d_ah_m == derived[b].d_ah_m && a < b);
  });
  n = std::min(n, layout.max_humans);
  for (int k = 0; k < n; ++k) {
    const Human& h = s.humans[order[k]];
    const HumanDerived& d = derived[order[k]];
    // The class the agent is told (the class-shuffle ablation permutes it).
    const int told = ToldClass(m, class_view, h.class_index);
    const PedClass& cls = m.classes[told];
    const Vec2 rel = h.pos - s.robot.pos;
    float* f = humans + k * layout.human_dim;
    // World → robot frame: x forward, y left.
    f[0] = static_cast<float>(ct * rel.x + st * rel.y);
    f[1] = static_cast<float>(-st * rel.x + ct * rel.y);
    f[2] = static_cast<float>(ct * h.vel.x + st * h.vel.y);
    f[3] = static_cast<float>(-st * h.vel.x + ct * h.vel.y);
    // The told class's body radius as well (class_permutation_keeps_radius).
    const bool relabel_radius =
        told != h.class_index && !m.cfg.observation().class_permutation_keeps_radius();
    f[4] = static_cast<float>(relabel_radius
                                  ? h.radius_m - m.classes[h.class_index].radius_m + cls.radius_m
                                  : h.radius_m);
    f[5] = static_cast<float>(d.d_ah_m);
    double rz = cls.static_zone_m;
    if (dynamic) {
      rz = told == h.class_index
               ? d.dz_radius_m
               : d.dz_radius_m - m.classes[h.class_index].static_zone_m + cls.static_zone_m;
    }
    f[6] = static_cast<float>(rz);
    f[7] = static_cast<float>(ra + rz);
    f[ObsLayout::kHumanContinuous + cls.id] = 1.0f;
    mask[k] = 1.0f;
  }

  float* r = out + layout.robot_offset;
  const Vec2 g = (shown_goal != nullptr ? *shown_goal : s.goal) - s.robot.pos;
  const double d_ag = g.Norm();
  const double gx = ct * g.x + st * g.y, gy = -st * g.x + ct * g.y;
  const double phi = std::atan2(gy, gx);
  if (max_steps <= 0) max_steps = m.cfg.world().max_steps();
  r[0] = static_cast<float>(d_ag);
  r[1] = static_cast<float>(s.robot.pos.x);
  r[2] = static_cast<float>(s.robot.pos.y);
  r[3] = static_cast<float>(s.robot.v_mps);
  r[4] = static_cast<float>(s.robot.w_radps);
  r[5] = static_cast<float>(ra);
  r[6] = static_cast<float>(phi);
  r[7] = static_cast<float>(std::cos(phi));
  r[8] = static_cast<float>(std::sin(phi));
  r[9] = static_cast<float>(std::min(1.0, static_cast<double>(s.step) / max_steps));
}

}  // namespace navsafe
