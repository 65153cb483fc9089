// client/cli/command_group.h: RunParsed runs the one parsed subcommand of a
// group and returns its exit code, nothing when none of the group's was
// parsed.
#include "client/cli/command_group.h"

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "gtest/gtest.h"

namespace crirl::cli {
namespace {

// A group of two subcommands, "alpha" (exit 0) and "beta" (exit 3), that
// records which ran.
struct TwoCommands {
  explicit TwoCommands(CLI::App& app) {
    group.Runs(app.add_subcommand("alpha", "first"), [this] {
      ran.push_back("alpha");
      return 0;
    });
    group.Runs(app.add_subcommand("beta", "second"), [this] {
      ran.push_back("beta");
      return 3;
    });
  }
  CommandGroup group;
  std::vector<std::string> ran;
};

TEST(CommandGroup, RunsOnlyTheParsedSubcommandAndReturnsItsExitCode) {
  CLI::App app("test");
  TwoCommands t(app);
  app.add_subcommand("other", "a subcommand of another group");
  app.require_subcommand(1);

  app.parse(std::vector<std::string>{"beta"});
  EXPECT_EQ(t.group.RunParsed(), 3);
  EXPECT_EQ(t.ran, std::vector<std::string>{"beta"});

  app.clear();
  app.parse(std::vector<std::string>{"alpha"});
  EXPECT_EQ(t.group.RunParsed(), 0);
  EXPECT_EQ(t.ran, (std::vector<std::string>{"beta", "alpha"}));

  app.clear();
  app.parse(std::vector<std::string>{"other"});
  EXPECT_EQ(t.group.RunParsed(), std::nullopt) << "another group's subcommand";
  EXPECT_EQ(t.ran.size(), 2u);
}

}  // namespace
}  // namespace crirl::cli
