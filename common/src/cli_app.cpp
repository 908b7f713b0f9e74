#include "navsafe/common/cli_app.h"

#include <spdlog/sinks/ansicolor_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "navsafe/common/cli.h"
#include "navsafe/common/version.h"

namespace navsafe {
namespace cli {

namespace {

std::string FormatDouble(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// The deepest subcommand selected on the command line (or the app itself).
const CLI::App* Selected(const CLI::App* app) {
  const CLI::App* cur = app;
  for (;;) {
    const auto subs = cur->get_subcommands();
    if (subs.empty()) return cur;
    cur = subs.front();
  }
}

}  // namespace

std::string FullName(const CLI::App* app) {
  std::string name = app->get_name();
  for (const CLI::App* p = app->get_parent(); p != nullptr; p = p->get_parent()) {
    name = p->get_name() + " " + name;
  }
  return name;
}

bool ColorAllowed(std::FILE* f) {
  const char* nc = std::getenv("NO_COLOR");
  if (nc != nullptr && *nc != '\0') return false;
  return f != nullptr && isatty(fileno(f)) == 1;
}

void ApplyNoColor() {
  const char* nc = std::getenv("NO_COLOR");
  if (nc == nullptr || *nc == '\0') return;
  spdlog::apply_all([](const std::shared_ptr<spdlog::logger>& logger) {
    for (auto& sink : logger->sinks()) {
      if (auto* s = dynamic_cast<spdlog::sinks::ansicolor_stdout_sink_mt*>(sink.get())) {
        s->set_color_mode(spdlog::color_mode::never);
      } else if (auto* e = dynamic_cast<spdlog::sinks::ansicolor_stderr_sink_mt*>(sink.get())) {
        e->set_color_mode(spdlog::color_mode::never);
      }
    }
  });
}

void Configure(CLI::App* app) {
  const std::string program = app->get_name();
  app->set_version_flag(
      "--version", [program] { return VersionText(program); },
      "Print the build (git describe, build type, compiler flags, ISA level) and exit");
  app->get_formatter()->label("Usage", "usage");
  app->get_formatter()->column_width(34);
  // A repeated single-valued option: the last one counts (as before CLI11).
  app->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
}

int UsageError(const CLI::App* app, const std::string& message, int usage_code) {
  const std::string name = FullName(app);
  std::string usage = name + " [OPTIONS]";
  if (!app->get_subcommands({}).empty() && app->get_subcommands().empty()) {
    usage += " SUBCOMMAND";
  }
  std::fprintf(stderr, "%s: %s\nusage: %s\nsee '%s --help'\n", name.c_str(), message.c_str(),
               usage.c_str(), name.c_str());
  return usage_code;
}

int Parse(CLI::App* app, int argc, char** argv, int usage_code) {
  ApplyNoColor();
  try {
    app->parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    // The selected subcommand's own help, named in full ("prog sub").
    std::cout << app->help() << std::flush;
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app->help("", CLI::AppFormatMode::All) << std::flush;
    return 0;
  } catch (const CLI::CallForVersion& e) {
    std::cout << e.what() << std::flush;
    return 0;
  } catch (const CLI::ParseError& e) {
    return UsageError(Selected(app), e.what(), usage_code);
  }
  return -1;
}

CLI::Option* AddParsed(CLI::App* app, const Names& names,
                       std::function<std::string(const std::string&)> parse,
                       const std::string& help, const std::string& type) {
  return AddParsedAs(
      app, names, [parse](const std::string&, const std::string& v) { return parse(v); }, help,
      type);
}

CLI::Option* AddParsedAs(CLI::App* app, const Names& names,
                         std::function<std::string(const std::string&, const std::string&)> parse,
                         const std::string& help, const std::string& type) {
  auto make = [&](const std::string& name) {
    const std::string flag = name;
    CLI::Option* o = app->add_option_function<std::string>(
        name,
        [parse, flag](const std::string& v) {
          const std::string err = parse(flag, v);
          if (!err.empty()) throw CLI::ValidationError(err);
        },
        help);
    o->type_name(type);
    return o;
  };
  CLI::Option* primary = make(names.name);
  for (const std::string& a : names.aliases) make(a)->group("");  // hidden
  return primary;
}

CLI::Option* AddInt(CLI::App* app, const Names& names, int* out, long long lo, long long hi,
                    const std::string& help) {
  return AddParsedAs(
             app, names,
             [out, lo, hi](const std::string& flag, const std::string& v) {
               long long n = 0;
               std::string err;
               if (!ParseIntArg(flag, v, lo, hi, &n, &err)) return err;
               *out = static_cast<int>(n);
               return std::string();
             },
             help, "INT")
      ->default_str(std::to_string(*out));
}

CLI::Option* AddInt64(CLI::App* app, const Names& names, int64_t* out, long long lo, long long hi,
                      const std::string& help) {
  return AddParsedAs(
             app, names,
             [out, lo, hi](const std::string& flag, const std::string& v) {
               long long n = 0;
               std::string err;
               if (!ParseIntArg(flag, v, lo, hi, &n, &err)) return err;
               *out = static_cast<int64_t>(n);
               return std::string();
             },
             help, "INT")
      ->default_str(std::to_string(*out));
}

CLI::Option* AddU64(CLI::App* app, const Names& names, uint64_t* out, const std::string& help) {
  return AddParsedAs(
             app, names,
             [out](const std::string& flag, const std::string& v) {
               std::string err;
               if (!ParseU64Arg(flag, v, out, &err)) return err;
               return std::string();
             },
             help, "UINT")
      ->default_str(std::to_string(*out));
}

CLI::Option* AddDouble(CLI::App* app, const Names& names, double* out, double lo, double hi,
                       const std::string& help) {
  return AddParsedAs(
             app, names,
             [out, lo, hi](const std::string& flag, const std::string& v) {
               std::string err;
               if (!ParseDoubleArg(flag, v, lo, hi, out, &err)) return err;
               return std::string();
             },
             help, "X")
      ->default_str(FormatDouble(*out));
}

CLI::Option* AddString(CLI::App* app, const Names& names, std::string* out, const std::string& help,
                       const std::string& type) {
  CLI::Option* o = AddParsed(
      app, names,
      [out](const std::string& v) {
        *out = v;
        return std::string();
      },
      help, type);
  if (!out->empty()) o->default_str(*out);
  return o;
}

CLI::Option* AddChoice(CLI::App* app, const Names& names, std::string* out,
                       const std::vector<std::string>& choices, const std::string& help) {
  std::string list, type;
  for (size_t i = 0; i < choices.size(); ++i) {
    list += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
    type += (i == 0 ? "" : "|") + choices[i];
  }
  CLI::Option* o = AddParsedAs(
      app, names,
      [out, choices, list](const std::string& flag, const std::string& v) {
        for (const std::string& c : choices) {
          if (v == c) {
            *out = v;
            return std::string();
          }
        }
        return flag + " must be " + list + ", not '" + v + "'";
      },
      help, type);
  if (!out->empty()) o->default_str(*out);
  return o;
}

CLI::Option* AddRepeated(CLI::App* app, const Names& names, std::vector<std::string>* out,
                         const std::string& help, const std::string& type) {
  auto make = [&](const std::string& name) {
    CLI::Option* o = app->add_option_function<std::string>(
        name, [out](const std::string& v) { out->push_back(v); }, help);
    // Every occurrence is delivered as it is parsed, in order.
    o->trigger_on_parse()->type_name(type)->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    return o;
  };
  CLI::Option* primary = make(names.name);
  for (const std::string& a : names.aliases) make(a)->group("");
  return primary;
}

CLI::Option* AddFlag(CLI::App* app, const Names& names, bool* out, const std::string& help) {
  CLI::Option* primary = app->add_flag(names.name, *out, help);
  for (const std::string& a : names.aliases) app->add_flag(a, *out, help)->group("");
  return primary;
}

}  // namespace cli
}  // namespace navsafe
