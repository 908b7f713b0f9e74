#include "navsafe/agent/agent_config.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <sstream>
#include <tuple>

#include "navsafe/common/file_io.h"

namespace navsafe {
namespace agent {

void FillAgentDefaults(pb::AgentConfig* cfg) {
  pb::NetworkConfig* n = cfg->mutable_network();
  if (n->lidar_sizes_size() == 0) {
    for (int s : {256, 128, 64}) n->add_lidar_sizes(s);
  }
  if (n->mlp_sizes_size() == 0) {
    for (int s : {128, 96, 32}) n->add_mlp_sizes(s);
  }
  if (n->shared_sizes_size() == 0) n->add_shared_sizes(128);
  cfg->mutable_ppo();
  cfg->mutable_trainer();
}

pb::AgentConfig DefaultAgentConfig() {
  pb::AgentConfig cfg;
  FillAgentDefaults(&cfg);
  return cfg;
}

namespace {

// Bounds on what one config may ask of memory (docs/configuration.md).
constexpr double kMaxNetworkParams = 64e6;
constexpr double kMaxTransitionsPerUpdate = 1 << 20;

Status Bad(const std::string& source, const std::string& field, const std::string& value,
           const std::string& why) {
  return Status::InvalidArgument(source + ": " + field + " = " + value + ": " + why);
}

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

Status ValidateAgentConfig(const pb::AgentConfig& cfg, const std::string& src) {
  const pb::NetworkConfig& n = cfg.network();
  if (n.lstm_hidden() < 1 || n.lstm_hidden() > 4096)
    return Bad(src, "network.lstm_hidden", Num(n.lstm_hidden()), "must be in [1, 4096]");
  if (n.max_humans_read() < 0)
    return Bad(src, "network.max_humans_read", Num(n.max_humans_read()), "must be ≥ 0");
  if (n.mlp_humans() < 0) return Bad(src, "network.mlp_humans", Num(n.mlp_humans()), "must be ≥ 0");
  auto sizes = [&](const google::protobuf::RepeatedField<int32_t>& r, const char* name) -> Status {
    for (int i = 0; i < r.size(); ++i) {
      if (r.Get(i) < 1 || r.Get(i) > 65536)
        return Bad(src, std::string("network.") + name + "[" + std::to_string(i) + "]",
                   Num(r.Get(i)), "must be in [1, 65536]");
    }
    return Status::Ok();
  };
  NAVSAFE_RETURN_IF_ERROR(sizes(n.lidar_sizes(), "lidar_sizes"));
  NAVSAFE_RETURN_IF_ERROR(sizes(n.mlp_sizes(), "mlp_sizes"));
  NAVSAFE_RETURN_IF_ERROR(sizes(n.shared_sizes(), "shared_sizes"));
  // Each size is bounded; so is their product (the weights, their gradients
  // and Adam's moments are four copies): a wide first layer is counted
  // against a 1024-input sensor.
  {
    double params = 4.0 * n.lstm_hidden() * (2.0 * n.lstm_hidden() + 64.0);
    for (const auto* r : {&n.lidar_sizes(), &n.mlp_sizes(), &n.shared_sizes()}) {
      double in = 1024.0;
      for (int32_t out : *r) {
        params += in * out;
        in = out;
      }
    }
    if (params > kMaxNetworkParams)
      return Bad(src, "network", Num(params) + " weights (about)",
                 "are more than " + Num(kMaxNetworkParams) + ": make the layers smaller");
  }
  if (n.max_humans_read() > 4096)
    return Bad(src, "network.max_humans_read", Num(n.max_humans_read()), "must be ≤ 4096");
  if (n.mlp_humans() > 4096)
    return Bad(src, "network.mlp_humans", Num(n.mlp_humans()), "must be ≤ 4096");
  if (!std::isfinite(n.init_log_std()) || n.init_log_std() < -20 || n.init_log_std() > 2)
    return Bad(src, "network.init_log_std", Num(n.init_log_std()), "must be in [-20, 2]");
  if (!(n.obs_clip() > 0) || !std::isfinite(n.obs_clip()))
    return Bad(src, "network.obs_clip", Num(n.obs_clip()), "must be finite and > 0");
  for (auto [v, name] : {std::pair<double, const char*>{n.init_gain_hidden(), "init_gain_hidden"},
                         {n.init_gain_actor(), "init_gain_actor"},
                         {n.init_gain_critic(), "init_gain_critic"}}) {
    if (!std::isfinite(v) || v <= 0)
      return Bad(src, std::string("network.") + name, Num(v), "must be finite and > 0");
  }

  const pb::PpoConfig& p = cfg.ppo();
  auto unit = [&](double v, const char* name, bool allow_zero) -> Status {
    if (!std::isfinite(v) || v < 0 || v > 1 || (!allow_zero && v == 0))
      return Bad(src, std::string("ppo.") + name, Num(v),
                 allow_zero ? "must be in [0, 1]" : "must be in (0, 1]");
    return Status::Ok();
  };
  NAVSAFE_RETURN_IF_ERROR(unit(p.gamma(), "gamma", false));
  NAVSAFE_RETURN_IF_ERROR(unit(p.gae_lambda(), "gae_lambda", true));
  if (!std::isfinite(p.clip_range()) || p.clip_range() <= 0 || p.clip_range() >= 1)
    return Bad(src, "ppo.clip_range", Num(p.clip_range()), "must be in (0, 1)");
  if (!std::isfinite(p.learning_rate()) || p.learning_rate() <= 0 || p.learning_rate() > 1)
    return Bad(src, "ppo.learning_rate", Num(p.learning_rate()), "must be in (0, 1]");
  if (p.num_envs() < 1 || p.num_envs() > 65536)
    return Bad(src, "ppo.num_envs", Num(p.num_envs()), "must be in [1, 65536]");
  if (p.rollout_steps() < 1 || p.rollout_steps() > 1000000)
    return Bad(src, "ppo.rollout_steps", Num(p.rollout_steps()), "must be in [1, 1e6]");
  if (double(p.num_envs()) * p.rollout_steps() > kMaxTransitionsPerUpdate)
    return Bad(src, "ppo.num_envs × ppo.rollout_steps",
               Num(double(p.num_envs()) * p.rollout_steps()) + " transitions per update",
               "must be ≤ " + Num(kMaxTransitionsPerUpdate) + " (the rollout is held in memory)");
  if (p.epochs() < 1 || p.epochs() > 1000)
    return Bad(src, "ppo.epochs", Num(p.epochs()), "must be in [1, 1000]");
  if (p.minibatch_size() < 1)
    return Bad(src, "ppo.minibatch_size", Num(p.minibatch_size()), "must be ≥ 1");
  for (auto [v, name] : {std::pair<double, const char*>{p.entropy_coef(), "entropy_coef"},
                         {p.value_coef(), "value_coef"},
                         {p.max_grad_norm(), "max_grad_norm"},
                         {p.value_clip_range(), "value_clip_range"},
                         {p.target_kl(), "target_kl"}}) {
    if (!std::isfinite(v) || v < 0)
      return Bad(src, std::string("ppo.") + name, Num(v), "must be finite and ≥ 0");
  }
  if (!std::isfinite(p.adam_beta1()) || p.adam_beta1() < 0 || p.adam_beta1() >= 1)
    return Bad(src, "ppo.adam_beta1", Num(p.adam_beta1()), "must be in [0, 1)");
  if (!std::isfinite(p.adam_beta2()) || p.adam_beta2() < 0 || p.adam_beta2() >= 1)
    return Bad(src, "ppo.adam_beta2", Num(p.adam_beta2()), "must be in [0, 1)");
  if (!std::isfinite(p.adam_eps()) || p.adam_eps() <= 0)
    return Bad(src, "ppo.adam_eps", Num(p.adam_eps()), "must be finite and > 0");
  for (auto [has, v, name] :
       {std::tuple<bool, double, const char*>{p.has_log_std_cap(), p.log_std_cap(), "log_std_cap"},
        {p.has_log_std_cap_final(), p.log_std_cap_final(), "log_std_cap_final"}}) {
    if (has && (!std::isfinite(v) || v < -20 || v > 2))
      return Bad(src, std::string("ppo.") + name, Num(v), "must be in [-20, 2]");
  }
  if (p.has_log_std_cap_final() && !p.has_log_std_cap())
    return Bad(src, "ppo.log_std_cap_final", Num(p.log_std_cap_final()),
               "needs ppo.log_std_cap (where the cap starts)");

  if (!std::isfinite(p.timeout_reward()) || std::fabs(p.timeout_reward()) > 1e6)
    return Bad(src, "ppo.timeout_reward", Num(p.timeout_reward()), "must be finite, |x| ≤ 1e6");
  if (p.has_timeout_reward() && p.timeout_reward() != 0 && !p.timeout_terminates())
    return Bad(src, "ppo.timeout_reward", Num(p.timeout_reward()),
               "is paid only when ppo.timeout_terminates is true");

  const pb::TrainerConfig& t = cfg.trainer();
  if (t.total_steps() < 1)
    return Bad(src, "trainer.total_steps", Num(double(t.total_steps())), "must be ≥ 1");
  if (t.threads() < 1 || t.threads() > 2)
    return Bad(src, "trainer.threads", Num(t.threads()), "must be 1 or 2");
  if (t.checkpoint_every_updates() < 0)
    return Bad(src, "trainer.checkpoint_every_updates", Num(t.checkpoint_every_updates()),
               "must be ≥ 0");
  if (t.checkpoint_keep_every() < 0)
    return Bad(src, "trainer.checkpoint_keep_every", Num(t.checkpoint_keep_every()), "must be ≥ 0");
  if (t.print_every_updates() < 0)
    return Bad(src, "trainer.print_every_updates", Num(t.print_every_updates()), "must be ≥ 0");
  return Status::Ok();
}

Status LoadAgentConfig(const std::string& path, pb::AgentConfig* out) {
  std::string text;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "agent config", kMaxTextFileBytes, &text));
  pb::AgentConfig cfg;
  const bool json = path.size() >= 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  if (json) {
    const auto st = google::protobuf::util::JsonStringToMessage(text, &cfg);
    if (!st.ok()) return Status::InvalidArgument(path + ": " + st.ToString());
  } else {
    struct Collector : google::protobuf::io::ErrorCollector {
      std::string msg;
      void AddError(int line, int col, const std::string& m) override {
        if (msg.empty())
          msg = "line " + std::to_string(line + 1) + ":" + std::to_string(col + 1) + ": " + m;
      }
    } errors;
    google::protobuf::TextFormat::Parser parser;
    parser.RecordErrorsTo(&errors);
    if (!parser.ParseFromString(text, &cfg)) {
      return Status::InvalidArgument(path + ": " + errors.msg);
    }
  }
  FillAgentDefaults(&cfg);
  NAVSAFE_RETURN_IF_ERROR(ValidateAgentConfig(cfg, path));
  *out = cfg;
  return Status::Ok();
}

Status ParseVariant(const std::string& name, pb::Variant* out) {
  if (name == "raw") {
    *out = pb::VARIANT_RAW;
  } else if (name == "sz") {
    *out = pb::VARIANT_SZ;
  } else if (name == "dz") {
    *out = pb::VARIANT_DZ;
  } else {
    return Status::InvalidArgument("variant '" + name + "': expected raw, sz or dz");
  }
  return Status::Ok();
}

const char* VariantName(pb::Variant v) {
  switch (v) {
    case pb::VARIANT_RAW:
      return "raw";
    case pb::VARIANT_SZ:
      return "sz";
    case pb::VARIANT_DZ:
      return "dz";
  }
  return "?";
}

void ApplyVariant(pb::Variant v, pb::AgentConfig* cfg, config::EnvConfig* env) {
  cfg->set_variant(v);
  switch (v) {
    case pb::VARIANT_RAW:
      env->mutable_reward()->set_variant(config::REWARD_BASE);
      env->mutable_observation()->set_zone_model(config::ZONE_STATIC);
      break;
    case pb::VARIANT_SZ:
      env->mutable_reward()->set_variant(config::REWARD_STATIC);
      env->mutable_observation()->set_zone_model(config::ZONE_STATIC);
      break;
    case pb::VARIANT_DZ:
      env->mutable_reward()->set_variant(config::REWARD_DYNAMIC);
      env->mutable_observation()->set_zone_model(env->zones().dynamic_model());
      break;
  }
  if (v != pb::VARIANT_RAW && cfg->network().encoder() == pb::ENCODER_NONE) {
    cfg->mutable_network()->set_encoder(pb::ENCODER_LSTM);
  }
}

pb::HumanEncoder EffectiveEncoder(const pb::AgentConfig& cfg) {
  if (cfg.variant() == pb::VARIANT_RAW) return pb::ENCODER_NONE;
  return cfg.network().encoder();
}

}  // namespace agent
}  // namespace navsafe
