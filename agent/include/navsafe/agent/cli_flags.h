// navsafe-agent's command line on CLI11 (navsafe/common/cli_app.h): each
// subcommand declares its flags as a table; CLI11 parses them (help,
// unknown flags, missing values) into flag -> value, and the commands then
// check the values with the strict parsers of navsafe/common/cli.h, so an
// error names the flag and the value. Old spellings are hidden aliases.
//
// Thread-safety: call from main() only.
#pragma once

#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "navsafe/common/cli_app.h"

namespace navsafe {
namespace agent {
namespace cli {

// The parsed flags of one subcommand, by their canonical name.
struct FlagValues {
  std::map<std::string, std::string> kv;  // valued flags
  std::set<std::string> on;               // flags without value
  bool Has(const std::string& k) const { return kv.count(k) != 0; }
  std::string Get(const std::string& k, const std::string& def = "") const {
    auto it = kv.find(k);
    return it == kv.end() ? def : it->second;
  }
  bool On(const std::string& f) const { return on.count(f) != 0; }
};

struct FlagSpec {
  FlagSpec(std::string n, std::string t, std::string h, std::vector<std::string> a = {})
      : name(std::move(n)), type(std::move(t)), help(std::move(h)), aliases(std::move(a)) {}
  std::string name;  // canonical, e.g. "--out-dir"
  std::string type;  // the value's placeholder; empty: a flag without value
  std::string help;
  std::vector<std::string> aliases;  // old spellings, accepted, not shown
};

// Registers `specs` on `app`, filling `values` while parsing.
inline void AddFlags(CLI::App* app, const std::vector<FlagSpec>& specs, FlagValues* values) {
  for (const FlagSpec& s : specs) {
    const std::string key = s.name;
    if (s.type.empty()) {
      app->add_flag_callback(
          s.name, [values, key] { values->on.insert(key); }, s.help);
      for (const std::string& a : s.aliases) {
        app->add_flag_callback(
               a, [values, key] { values->on.insert(key); }, s.help)
            ->group("");
      }
    } else {
      navsafe::cli::AddParsed(
          app, navsafe::cli::Names(s.name, s.aliases),
          [values, key](const std::string& v) {
            values->kv[key] = v;
            return std::string();
          },
          s.help, s.type);
    }
  }
}

// The flags of `values` that are among `names` (for "only with ..." checks).
inline std::vector<std::string> GivenAmong(const FlagValues& values,
                                           const std::vector<FlagSpec>& names) {
  std::vector<std::string> out;
  for (const FlagSpec& s : names) {
    if (values.Has(s.name) || values.On(s.name)) out.push_back(s.name);
  }
  return out;
}

}  // namespace cli
}  // namespace agent
}  // namespace navsafe
