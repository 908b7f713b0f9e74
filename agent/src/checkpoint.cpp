#include "navsafe/agent/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "navsafe/agent/agent_config.h"
#include "navsafe/common/file_io.h"

namespace navsafe {
namespace agent {

namespace {
// The largest checkpoint read (the default network is ~1 MB).
constexpr size_t kMaxCheckpointBytes = size_t(1) << 30;

constexpr char kMagic[8] = {'N', 'S', 'A', 'G', 'C', 'K', 'P', '1'};
constexpr size_t kHeader = 24;

// FNV-1a 64's step with an offset basis of 1469598103934665603: the
// standard's 14695981039346656037 lost its last digit when this was first
// written. Any basis detects corruption as well; it stays, since every
// checkpoint written so far (the shipped policies among them) carries it.
uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

void PutU64(uint64_t v, char* out) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((v >> (8 * i)) & 0xff);
}

uint64_t GetU64(const char* in) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= uint64_t(static_cast<unsigned char>(in[i])) << (8 * i);
  return v;
}

std::string FloatsToBytes(const std::vector<float>& v) {
  std::string s(v.size() * sizeof(float), '\0');
  if (!v.empty()) std::memcpy(&s[0], v.data(), s.size());
  return s;
}

Status BytesToFloats(const std::string& bytes, size_t n, const char* what,
                     std::vector<float>* out) {
  if (bytes.size() != n * sizeof(float)) {
    return Status::InvalidArgument(std::string(what) + ": expected " + std::to_string(n) +
                                   " floats, checkpoint has " +
                                   std::to_string(bytes.size() / sizeof(float)));
  }
  out->resize(n);
  if (n > 0) std::memcpy(out->data(), bytes.data(), bytes.size());
  for (size_t j = 0; j < n; ++j) {
    if (!std::isfinite((*out)[j])) {
      return Status::Corrupt(std::string(what) + "[" + std::to_string(j) + "] is not finite");
    }
  }
  return Status::Ok();
}

}  // namespace

Status WriteCheckpointFile(const std::string& path, const pb::Checkpoint& ckpt) {
  std::string payload;
  if (!ckpt.SerializeToString(&payload)) {
    return Status::Internal(path + ": checkpoint serialisation failed");
  }
  char header[kHeader];
  std::memcpy(header, kMagic, 8);
  PutU64(payload.size(), header + 8);
  PutU64(Fnv1a(payload), header + 16);
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return Status::IoError(tmp + ": cannot create: " + std::strerror(errno));
  auto write_all = [fd](const char* p, size_t n) {
    while (n > 0) {
      const ssize_t w = ::write(fd, p, n);
      if (w < 0) {
        if (errno == EINTR) continue;
        return false;
      }
      p += w;
      n -= size_t(w);
    }
    return true;
  };
  const bool ok =
      write_all(header, kHeader) && write_all(payload.data(), payload.size()) && ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok) {
    std::remove(tmp.c_str());
    return Status::IoError(tmp + ": write failed: " + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    return Status::IoError(path + ": rename from " + tmp + " failed: " + std::strerror(e));
  }
  return Status::Ok();
}

Status ReadCheckpointFile(const std::string& path, pb::Checkpoint* ckpt) {
  std::string data;
  NAVSAFE_RETURN_IF_ERROR(ReadWholeFile(path, "checkpoint", kMaxCheckpointBytes, &data));
  if (data.size() < kHeader) {
    return Status::Corrupt(path + ": truncated checkpoint (" + std::to_string(data.size()) +
                           " bytes, header needs " + std::to_string(kHeader) + ")");
  }
  if (std::memcmp(data.data(), kMagic, 8) != 0) {
    return Status::Corrupt(path + ": not a navsafe agent checkpoint (bad magic)");
  }
  const uint64_t len = GetU64(data.data() + 8);
  if (data.size() - kHeader != len) {
    return Status::Corrupt(path + ": truncated or padded checkpoint (payload " +
                           std::to_string(data.size() - kHeader) + " bytes, header says " +
                           std::to_string(len) + ")");
  }
  const std::string payload = data.substr(kHeader);
  if (Fnv1a(payload) != GetU64(data.data() + 16)) {
    return Status::Corrupt(path + ": checkpoint payload hash mismatch (corrupted)");
  }
  pb::Checkpoint c;
  if (!c.ParseFromString(payload)) {
    return Status::Corrupt(path + ": checkpoint payload does not parse");
  }
  if (c.format_version() != kCheckpointFormatVersion) {
    return Status::InvalidArgument(path + ": checkpoint format_version " +
                                   std::to_string(c.format_version()) + ", this build reads " +
                                   std::to_string(kCheckpointFormatVersion));
  }
  *ckpt = std::move(c);
  return Status::Ok();
}

void LayoutToProto(const ObsLayout& L, pb::ObsLayoutProto* out) {
  out->set_num_beams(L.num_beams);
  out->set_max_humans(L.max_humans);
  out->set_class_capacity(L.class_capacity);
  out->set_human_dim(L.human_dim);
  out->set_robot_dim(ObsLayout::kRobotDim);
  out->set_size(L.size);
}

std::string LayoutMismatch(const pb::ObsLayoutProto& s, const ObsLayout& L) {
  std::ostringstream os;
  auto cmp = [&](const char* name, int saved, int now) {
    if (saved != now)
      os << (os.tellp() > 0 ? ", " : "") << "layout." << name << ": checkpoint " << saved
         << ", env " << now;
  };
  cmp("num_beams", s.num_beams(), L.num_beams);
  cmp("max_humans", s.max_humans(), L.max_humans);
  cmp("class_capacity", s.class_capacity(), L.class_capacity);
  cmp("human_dim", s.human_dim(), L.human_dim);
  cmp("robot_dim", s.robot_dim(), ObsLayout::kRobotDim);
  cmp("size", s.size(), L.size);
  return os.str();
}

void PolicyToCheckpoint(const Policy& policy, pb::Checkpoint* ckpt) {
  ckpt->set_format_version(kCheckpointFormatVersion);
  *ckpt->mutable_agent() = policy.config();
  LayoutToProto(policy.layout(), ckpt->mutable_layout());
  const auto& ps = policy.net().params();
  ckpt->set_params(FloatsToBytes(ps.values()));
  ckpt->clear_param_names();
  ckpt->clear_param_sizes();
  for (const auto& e : ps.entries()) {
    ckpt->add_param_names(e.name);
    ckpt->add_param_sizes(int64_t(e.rows) * e.cols);
  }
  policy.normalizer().ToProto(ckpt->mutable_normalizer());
}

Status PolicyFromCheckpoint(const pb::Checkpoint& ckpt, Policy* policy) {
  const std::string lm = LayoutMismatch(ckpt.layout(), policy->layout());
  if (!lm.empty()) return Status::InvalidArgument("checkpoint does not fit: " + lm);
  auto& ps = policy->net().params();
  const auto& es = ps.entries();
  if (ckpt.param_names_size() != int(es.size()) || ckpt.param_sizes_size() != int(es.size())) {
    return Status::InvalidArgument("checkpoint has " + std::to_string(ckpt.param_names_size()) +
                                   " parameter tensors, the configured network " +
                                   std::to_string(es.size()));
  }
  for (size_t h = 0; h < es.size(); ++h) {
    const int64_t n = int64_t(es[h].rows) * es[h].cols;
    if (ckpt.param_names(int(h)) != es[h].name || ckpt.param_sizes(int(h)) != n) {
      return Status::InvalidArgument(
          "checkpoint parameter " + std::to_string(h) + " is '" + ckpt.param_names(int(h)) + "' (" +
          std::to_string(ckpt.param_sizes(int(h))) + " values), the network expects '" +
          es[h].name + "' (" + std::to_string(n) + ")");
    }
  }
  std::vector<float> values;
  NAVSAFE_RETURN_IF_ERROR(BytesToFloats(ckpt.params(), ps.size(), "params", &values));
  NAVSAFE_RETURN_IF_ERROR(policy->normalizer().FromProto(ckpt.normalizer()));
  ps.values() = std::move(values);
  ps.ZeroGrad();
  return Status::Ok();
}

Status MakePolicyFromCheckpoint(const pb::Checkpoint& ckpt, const ObsLayout& layout,
                                std::unique_ptr<Policy>* out) {
  const std::string lm = LayoutMismatch(ckpt.layout(), layout);
  if (!lm.empty()) return Status::InvalidArgument("checkpoint does not fit: " + lm);
  // The network is built from the checkpoint's own config: check it as a
  // config file is checked before allocating anything.
  NAVSAFE_RETURN_IF_ERROR(ValidateAgentConfig(ckpt.agent(), "checkpoint's agent config"));
  auto p = std::make_unique<Policy>(ckpt.agent(), layout);
  NAVSAFE_RETURN_IF_ERROR(PolicyFromCheckpoint(ckpt, p.get()));
  *out = std::move(p);
  return Status::Ok();
}

void AdamToCheckpoint(const Adam& adam, pb::Checkpoint* ckpt) {
  ckpt->set_adam_m(FloatsToBytes(adam.m()));
  ckpt->set_adam_v(FloatsToBytes(adam.v()));
  ckpt->set_adam_step(adam.step());
}

Status AdamFromCheckpoint(const pb::Checkpoint& ckpt, Adam* adam) {
  std::vector<float> m, v;
  NAVSAFE_RETURN_IF_ERROR(BytesToFloats(ckpt.adam_m(), adam->size(), "adam_m", &m));
  NAVSAFE_RETURN_IF_ERROR(BytesToFloats(ckpt.adam_v(), adam->size(), "adam_v", &v));
  for (size_t j = 0; j < v.size(); ++j) {
    if (v[j] < 0) return Status::Corrupt("adam_v[" + std::to_string(j) + "] is negative");
  }
  if (ckpt.adam_step() < 0) {
    return Status::Corrupt("adam_step is " + std::to_string(ckpt.adam_step()));
  }
  adam->m() = std::move(m);
  adam->v() = std::move(v);
  adam->set_step(ckpt.adam_step());
  return Status::Ok();
}

Status RestoreTraining(const pb::Checkpoint& c, const std::string& path,
                       const pb::AgentConfig& agent, const config::EnvConfig& env, Policy* policy,
                       Adam* adam, TrainingState* out) {
  auto mismatch = [&](const std::string& what) {
    return Status::InvalidArgument(path + ": mismatched checkpoint: " + what);
  };
  if (c.agent().variant() != agent.variant()) {
    return mismatch(std::string("variant ") + VariantName(c.agent().variant()) + ", this run " +
                    VariantName(agent.variant()));
  }
  if (EffectiveEncoder(c.agent()) != EffectiveEncoder(agent)) {
    return mismatch("network.encoder " + pb::HumanEncoder_Name(EffectiveEncoder(c.agent())) +
                    ", this run " + pb::HumanEncoder_Name(EffectiveEncoder(agent)));
  }
  if (c.env().reward().variant() != env.reward().variant()) {
    return mismatch("env reward.variant " + config::RewardVariant_Name(c.env().reward().variant()) +
                    ", this run " + config::RewardVariant_Name(env.reward().variant()));
  }
  if (c.env().observation().zone_model() != env.observation().zone_model()) {
    return mismatch("env observation.zone_model " +
                    config::ZoneModel_Name(c.env().observation().zone_model()) + ", this run " +
                    config::ZoneModel_Name(env.observation().zone_model()));
  }
  Status st = PolicyFromCheckpoint(c, policy);
  if (!st.ok()) return mismatch(st.message());
  st = AdamFromCheckpoint(c, adam);
  if (!st.ok()) return Status::Corrupt(path + ": " + st.message());
  if (c.env_steps() < 0 || c.updates() < 0 || c.episodes() < 0) {
    return Status::Corrupt(path + ": negative step counters");
  }
  if (c.rng().s_size() != 4) {
    return Status::Corrupt(path + ": rng state has " + std::to_string(c.rng().s_size()) +
                           " words, expected 4");
  }
  for (int i = 0; i < 4; ++i) out->rng.s[i] = c.rng().s(i);
  out->rng.spare = c.rng().spare_normal();
  out->rng.has_spare = c.rng().spare_valid();
  out->env_steps = c.env_steps();
  out->updates = c.updates();
  out->episodes = c.episodes();
  out->curriculum_stage = c.curriculum_stage();
  return Status::Ok();
}

}  // namespace agent
}  // namespace navsafe
