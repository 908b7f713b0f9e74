// The command line of every navsafe executable, on CLI11: one set of
// conventions for all of them.
//
// - `-h`/`--help` anywhere prints the help of the (sub)command to stdout and
//   exits 0; `--version` prints the build (navsafe/common/version.h).
// - A bad command line prints the error, the usage line and "see '... --help'"
//   to stderr and exits with the tool's usage code (2 unless it documents
//   another); an unknown flag is named, a bad value names the flag and the
//   value ("--episodes 'abc': expected an integer in [1, 100000000]").
// - NO_COLOR (set and not empty, https://no-color.org) turns off colour in
//   the logs.
// - Old spellings of a flag stay accepted as hidden aliases.
//
// Not thread-safe: used from main() before any thread starts.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

namespace navsafe {
namespace cli {

// A flag's names: the one shown in --help, and old spellings still
// accepted but not shown.
struct Names {
  Names(const char* n) : name(n) {}             // NOLINT: a plain "--flag"
  Names(std::string n) : name(std::move(n)) {}  // NOLINT
  Names(std::string n, std::vector<std::string> old)
      : name(std::move(n)), aliases(std::move(old)) {}
  std::string name;
  std::vector<std::string> aliases;
};

// Applies the conventions to a top-level app: the --version flag, the help
// layout ("usage: ..."), and the last value winning for a repeated option.
// Subcommands added later inherit them.
void Configure(CLI::App* app);

// Parses the command line. Returns -1 when the program should go on, else
// the exit code to return from main: 0 after --help or --version, or
// `usage_code` after a bad command line (the message on stderr).
int Parse(CLI::App* app, int argc, char** argv, int usage_code = 2);

// A command line that parsed but does not make sense (a check across flags):
// prints "PROGRAM [SUB]: message", the usage line and where help is, to
// stderr; returns `usage_code`. `app` is the (sub)command it concerns.
int UsageError(const CLI::App* app, const std::string& message, int usage_code = 2);

// The full name of a (sub)command, e.g. "navsafe-agent train".
std::string FullName(const CLI::App* app);

// Whether colour may be written to `f`: a terminal, and NO_COLOR unset or
// empty.
bool ColorAllowed(std::FILE* f);
// Turns spdlog's colours off for every logger registered so far when
// NO_COLOR asks for it (Parse calls it).
void ApplyNoColor();

// Options whose values navsafe's strict parsers check (navsafe/common/cli.h):
// "12x", "1e3", out-of-range values are refused by flag and value, never
// read as 0 or wrapped. The default shown in --help is the target's value
// at the time of the call.
CLI::Option* AddInt(CLI::App* app, const Names& names, int* out, long long lo, long long hi,
                    const std::string& help);
CLI::Option* AddInt64(CLI::App* app, const Names& names, int64_t* out, long long lo, long long hi,
                      const std::string& help);
CLI::Option* AddU64(CLI::App* app, const Names& names, uint64_t* out, const std::string& help);
CLI::Option* AddDouble(CLI::App* app, const Names& names, double* out, double lo, double hi,
                       const std::string& help);
CLI::Option* AddString(CLI::App* app, const Names& names, std::string* out, const std::string& help,
                       const std::string& type = "TEXT");
// One of `choices`; else "--set must be paper, hard or crossing, not 'x'".
CLI::Option* AddChoice(CLI::App* app, const Names& names, std::string* out,
                       const std::vector<std::string>& choices, const std::string& help);
// Each occurrence appends its value (e.g. --scenario A --scenario B).
CLI::Option* AddRepeated(CLI::App* app, const Names& names, std::vector<std::string>* out,
                         const std::string& help, const std::string& type = "TEXT");
// An option whose value `parse` reads; it returns "" or the error text
// (which should name the flag and the value).
CLI::Option* AddParsed(CLI::App* app, const Names& names,
                       std::function<std::string(const std::string&)> parse,
                       const std::string& help, const std::string& type = "TEXT");
// The same, `parse` also given the spelling used (an alias or the name).
CLI::Option* AddParsedAs(
    CLI::App* app, const Names& names,
    std::function<std::string(const std::string& flag, const std::string& value)> parse,
    const std::string& help, const std::string& type = "TEXT");
// A flag without value.
CLI::Option* AddFlag(CLI::App* app, const Names& names, bool* out, const std::string& help);

}  // namespace cli
}  // namespace navsafe
