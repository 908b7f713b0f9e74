#include "navsafe/common/env_fingerprint.h"

#include <cstdio>
#include <set>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/text_format.h>

namespace navsafe {

namespace {

namespace pb = google::protobuf;

// Fields whose presence changes what the simulation does (has_*() read).
bool PresenceMatters(const pb::FieldDescriptor* f) {
  static const std::set<std::string> kNames = {
      "navsafe.config.WorldConfig.num_static_obstacles_min",
      "navsafe.config.PedestrianClass.reward_zone_m",
  };
  return kNames.count(f->full_name()) != 0;
}

void SetDefault(pb::Message* m, const pb::FieldDescriptor* f) {
  const pb::Reflection* r = m->GetReflection();
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
      r->SetInt32(m, f, f->default_value_int32());
      break;
    case pb::FieldDescriptor::CPPTYPE_INT64:
      r->SetInt64(m, f, f->default_value_int64());
      break;
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      r->SetUInt32(m, f, f->default_value_uint32());
      break;
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      r->SetUInt64(m, f, f->default_value_uint64());
      break;
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
      r->SetDouble(m, f, f->default_value_double());
      break;
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      r->SetFloat(m, f, f->default_value_float());
      break;
    case pb::FieldDescriptor::CPPTYPE_BOOL:
      r->SetBool(m, f, f->default_value_bool());
      break;
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      r->SetEnum(m, f, f->default_value_enum());
      break;
    case pb::FieldDescriptor::CPPTYPE_STRING:
      r->SetString(m, f, f->default_value_string());
      break;
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
}

void FillDefaults(pb::Message* m) {
  const pb::Descriptor* d = m->GetDescriptor();
  const pb::Reflection* r = m->GetReflection();
  for (int k = 0; k < d->field_count(); ++k) {
    const pb::FieldDescriptor* f = d->field(k);
    if (f->is_repeated()) {
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        for (int j = 0; j < r->FieldSize(*m, f); ++j)
          FillDefaults(r->MutableRepeatedMessage(m, f, j));
      }
      continue;
    }
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      FillDefaults(r->MutableMessage(m, f));
      continue;
    }
    if (f->containing_oneof() != nullptr) continue;  // a oneof's choice is its presence
    if (!r->HasField(*m, f) && !PresenceMatters(f)) SetDefault(m, f);
  }
}

std::string ValueText(const pb::Message& m, const pb::FieldDescriptor* f, int index) {
  std::string s;
  pb::TextFormat::PrintFieldValueToString(m, f, index, &s);
  return s;
}

void Diff(const pb::Message& a, const pb::Message& b, const std::string& prefix,
          std::vector<std::string>* out) {
  const pb::Descriptor* d = a.GetDescriptor();
  const pb::Reflection* r = a.GetReflection();
  for (int k = 0; k < d->field_count(); ++k) {
    const pb::FieldDescriptor* f = d->field(k);
    const std::string name = prefix + f->name();
    const bool msg = f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE;
    if (f->is_repeated()) {
      const int na = r->FieldSize(a, f), nb = r->FieldSize(b, f);
      if (na != nb) {
        out->push_back(name + ": " + std::to_string(na) + " vs " + std::to_string(nb) + " entries");
        continue;
      }
      for (int j = 0; j < na; ++j) {
        const std::string at = name + "[" + std::to_string(j) + "]";
        if (msg) {
          Diff(r->GetRepeatedMessage(a, f, j), r->GetRepeatedMessage(b, f, j), at + ".", out);
        } else if (ValueText(a, f, j) != ValueText(b, f, j)) {
          out->push_back(at + ": " + ValueText(a, f, j) + " vs " + ValueText(b, f, j));
        }
      }
      continue;
    }
    if (msg) {
      Diff(r->GetMessage(a, f), r->GetMessage(b, f), name + ".", out);
      continue;
    }
    const bool ha = r->HasField(a, f), hb = r->HasField(b, f);
    const std::string va = ha ? ValueText(a, f, -1) : "(unset)";
    const std::string vb = hb ? ValueText(b, f, -1) : "(unset)";
    if (ha != hb || va != vb) out->push_back(name + ": " + va + " vs " + vb);
  }
}

}  // namespace

config::EnvConfig CanonicalEnvConfig(const config::EnvConfig& cfg) {
  config::EnvConfig c = cfg;
  FillDefaults(&c);
  const std::string& map = c.world().map_yaml();
  const auto slash = map.find_last_of('/');
  if (slash != std::string::npos) c.mutable_world()->set_map_yaml(map.substr(slash + 1));
  return c;
}

uint64_t EnvFingerprint(const config::EnvConfig& cfg) {
  const config::EnvConfig c = CanonicalEnvConfig(cfg);
  std::string bytes;
  {
    pb::io::StringOutputStream raw(&bytes);
    pb::io::CodedOutputStream out(&raw);
    out.SetSerializationDeterministic(true);
    c.SerializeToCodedStream(&out);
  }
  uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : bytes) {
    h ^= ch;
    h *= 1099511628211ull;
  }
  return h == 0 ? 1 : h;
}

std::string FingerprintToString(uint64_t fp) {
  char b[24];
  std::snprintf(b, sizeof(b), "0x%016llx", static_cast<unsigned long long>(fp));
  return b;
}

std::vector<std::string> EnvConfigDiff(const config::EnvConfig& a, const config::EnvConfig& b) {
  std::vector<std::string> out;
  Diff(CanonicalEnvConfig(a), CanonicalEnvConfig(b), "", &out);
  return out;
}

std::string EnvConfigToText(const config::EnvConfig& cfg) {
  std::string s;
  pb::TextFormat::PrintToString(CanonicalEnvConfig(cfg), &s);
  return s;
}

Status EnvConfigFromText(const std::string& text, config::EnvConfig* out) {
  config::EnvConfig c;
  if (!pb::TextFormat::ParseFromString(text, &c)) {
    return Status::InvalidArgument("env config text does not parse as navsafe.config.EnvConfig");
  }
  *out = std::move(c);
  return Status::Ok();
}

}  // namespace navsafe
