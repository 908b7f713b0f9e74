// The shared command-line conventions (navsafe/common/cli_app.h): values
// refused by flag and value, hidden aliases, choices, repeated options, the
// exit codes of --help, --version and a bad command line.
#include "navsafe/common/cli_app.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ansicolor_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "navsafe/common/version.h"

namespace navsafe {
namespace cli {
namespace {

// argv from words (argv[0] = "prog").
struct Argv {
  explicit Argv(std::vector<std::string> w) : words(std::move(w)) {
    words.insert(words.begin(), "prog");
    for (auto& s : words) ptrs.push_back(s.data());
  }
  int argc() const { return int(ptrs.size()); }
  char** argv() { return ptrs.data(); }
  std::vector<std::string> words;
  std::vector<char*> ptrs;
};

// The error CLI11 raises for `words`, or "" when they parse.
std::string ErrorOf(CLI::App* app, std::vector<std::string> words) {
  Argv a(std::move(words));
  try {
    app->parse(a.argc(), a.argv());
  } catch (const CLI::ParseError& e) {
    return e.what();
  }
  return "";
}

TEST(CliApp, NumbersAreCheckedByFlagAndValue) {
  CLI::App app("test", "prog");
  Configure(&app);
  int episodes = 20;
  uint64_t seed = 1;
  double rate = 100;
  AddInt(&app, "--episodes", &episodes, 1, 1000, "");
  AddU64(&app, "--seed", &seed, "");
  AddDouble(&app, "--rate", &rate, 0.001, 1e6, "");
  EXPECT_EQ(ErrorOf(&app, {"--episodes", "12x"}),
            "--episodes '12x': expected an integer in [1, 1000]");
  EXPECT_EQ(episodes, 20);  // untouched
  EXPECT_EQ(ErrorOf(&app, {"--episodes", "0"}), "--episodes '0': expected an integer in [1, 1000]");
  EXPECT_EQ(ErrorOf(&app, {"--seed", "-1"}),
            "--seed '-1': expected an unsigned integer in [0, 2^64 - 1]");
  EXPECT_EQ(ErrorOf(&app, {"--rate", "1e-300"}),
            "--rate '1e-300': expected a number in [0.001, 1e+06]");
  EXPECT_EQ(ErrorOf(&app, {"--episodes", "7", "--seed", "18446744073709551615", "--rate=2.5"}), "");
  EXPECT_EQ(episodes, 7);
  EXPECT_EQ(seed, 18446744073709551615ull);
  EXPECT_EQ(rate, 2.5);
  // Repeated: the last one counts.
  EXPECT_EQ(ErrorOf(&app, {"--episodes", "3", "--episodes", "4"}), "");
  EXPECT_EQ(episodes, 4);
}

TEST(CliApp, UnknownFlagsAndMissingValuesAreNamed) {
  CLI::App app("test", "prog");
  Configure(&app);
  int n = 0;
  AddInt(&app, "--n", &n, 0, 10, "");
  EXPECT_NE(ErrorOf(&app, {"--no-such-flag"}).find("--no-such-flag"), std::string::npos);
  EXPECT_NE(ErrorOf(&app, {"--n"}).find("--n"), std::string::npos);
}

TEST(CliApp, AnOldSpellingIsAHiddenAlias) {
  CLI::App app("test", "prog");
  Configure(&app);
  std::string out;
  int k = 0;
  AddString(&app, {"--out-dir", {"--out"}}, &out, "Output directory", "DIR");
  AddInt(&app, {"--env-id", {"--env"}}, &k, 0, 9, "");
  EXPECT_EQ(ErrorOf(&app, {"--out", "runs/a"}), "");
  EXPECT_EQ(out, "runs/a");
  EXPECT_EQ(ErrorOf(&app, {"--out-dir", "runs/b"}), "");
  EXPECT_EQ(out, "runs/b");
  // An error names the spelling the user typed.
  EXPECT_EQ(ErrorOf(&app, {"--env", "x"}), "--env 'x': expected an integer in [0, 9]");
  const std::string help = app.help();
  EXPECT_NE(help.find("--out-dir"), std::string::npos) << help;
  EXPECT_EQ(help.find("--out "), std::string::npos) << help;
  EXPECT_EQ(help.find("--env "), std::string::npos) << help;
  EXPECT_NE(help.find("usage: prog"), std::string::npos) << help;
}

TEST(CliApp, ChoicesListWhatIsAllowed) {
  CLI::App app("test", "prog");
  Configure(&app);
  std::string set = "paper";
  AddChoice(&app, "--set", &set, {"paper", "hard", "crossing"}, "");
  EXPECT_EQ(ErrorOf(&app, {"--set", "crossed"}),
            "--set must be paper, hard or crossing, not 'crossed'");
  EXPECT_EQ(set, "paper");
  EXPECT_EQ(ErrorOf(&app, {"--set", "hard"}), "");
  EXPECT_EQ(set, "hard");
}

TEST(CliApp, RepeatedOptionsKeepEveryValueInOrder) {
  CLI::App app("test", "prog");
  Configure(&app);
  std::vector<std::string> files;
  bool flag = false;
  AddRepeated(&app, "--scenario", &files, "", "FILE");
  AddFlag(&app, "--eval", &flag, "");
  EXPECT_EQ(ErrorOf(&app, {"--scenario", "b", "--eval", "--scenario", "a"}), "");
  EXPECT_EQ(files, (std::vector<std::string>{"b", "a"}));
  EXPECT_TRUE(flag);
  // One value per occurrence: a second word is not swallowed.
  files.clear();
  EXPECT_NE(ErrorOf(&app, {"--scenario", "a", "b"}), "");
}

TEST(CliApp, ParseReturnsTheExitCode) {
  auto make = [](CLI::App* app, int* n) {
    Configure(app);
    AddInt(app, "--n", n, 0, 10, "");
    app->add_subcommand("sub", "a subcommand");
  };
  int n = 0;
  {
    CLI::App app("test", "prog");
    make(&app, &n);
    Argv a({"--n", "3"});
    EXPECT_EQ(Parse(&app, a.argc(), a.argv()), -1);  // go on
    EXPECT_EQ(n, 3);
  }
  {
    CLI::App app("test", "prog");
    make(&app, &n);
    Argv a({"--n", "3", "--help"});
    testing::internal::CaptureStdout();
    EXPECT_EQ(Parse(&app, a.argc(), a.argv()), 0);
    const std::string out = testing::internal::GetCapturedStdout();
    EXPECT_NE(out.find("usage: prog"), std::string::npos) << out;
  }
  {
    CLI::App app("test", "prog");
    make(&app, &n);
    Argv a({"sub", "--help"});  // the subcommand's own help
    testing::internal::CaptureStdout();
    EXPECT_EQ(Parse(&app, a.argc(), a.argv()), 0);
    const std::string out = testing::internal::GetCapturedStdout();
    EXPECT_NE(out.find("usage: prog sub"), std::string::npos) << out;
  }
  {
    CLI::App app("test", "prog");
    make(&app, &n);
    Argv a({"--version"});
    testing::internal::CaptureStdout();
    EXPECT_EQ(Parse(&app, a.argc(), a.argv()), 0);
    const std::string out = testing::internal::GetCapturedStdout();
    EXPECT_EQ(out, VersionText("prog"));
  }
  {
    CLI::App app("test", "prog");
    make(&app, &n);
    Argv a({"--n", "99"});
    testing::internal::CaptureStderr();
    EXPECT_EQ(Parse(&app, a.argc(), a.argv(), 7), 7);
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_EQ(err,
              "prog: --n '99': expected an integer in [0, 10]\nusage: prog [OPTIONS] "
              "SUBCOMMAND\nsee 'prog --help'\n");
  }
}

TEST(CliApp, VersionNamesTheBuild) {
  const BuildInfo& b = GetBuildInfo();
  EXPECT_FALSE(b.git_describe.empty());
  EXPECT_FALSE(b.build_type.empty());
  EXPECT_NE(b.cxx_flags.find("-march=" + b.arch), std::string::npos) << b.cxx_flags;
  EXPECT_NE(b.sim_core_flags.find("-ffp-contract=off"), std::string::npos);
  const std::string v = VersionText("navsafe-x");
  EXPECT_EQ(v.rfind("navsafe-x " + b.version + " (git " + b.git_describe + ")\n", 0), 0u) << v;
  EXPECT_NE(v.find("ISA level: -march=" + b.arch), std::string::npos) << v;
}

TEST(CliApp, NoColorTurnsColourOff) {
  ::setenv("NO_COLOR", "1", 1);
  EXPECT_FALSE(ColorAllowed(stdout));
  ::setenv("NO_COLOR", "", 1);  // empty: as unset (no-color.org)
  // Colour then depends on a terminal, which a test's stdout is not here.
  EXPECT_EQ(ColorAllowed(stdout), isatty(fileno(stdout)) == 1);
  // The logs: a colour sink forced on is turned off by NO_COLOR.
  auto sink = std::make_shared<spdlog::sinks::ansicolor_stderr_sink_mt>();
  sink->set_color_mode(spdlog::color_mode::always);
  auto logger = std::make_shared<spdlog::logger>("cli_app_test", sink);
  spdlog::register_logger(logger);
  ::unsetenv("NO_COLOR");
  ApplyNoColor();
  EXPECT_TRUE(sink->should_color());  // unset: left alone
  ::setenv("NO_COLOR", "1", 1);
  ApplyNoColor();
  EXPECT_FALSE(sink->should_color());
  spdlog::drop("cli_app_test");
  ::unsetenv("NO_COLOR");
}

}  // namespace
}  // namespace cli
}  // namespace navsafe
