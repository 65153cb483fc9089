// client/cli/choice_flag.h: a choice flag shows its choices and default in
// --help, takes a listed value and refuses any other naming the flag; a
// list of choices checks every comma-separated item.
#include "client/cli/choice_flag.h"

#include <algorithm>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace crirl::cli {
namespace {

using ::testing::HasSubstr;

// Parses `args` (after the program name); the CLI11 error message, "" on success.
std::string Parse(CLI::App& app, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());  // CLI11 takes the vector form back to front
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    return e.what();
  }
  return "";
}

TEST(AddChoice, HelpShowsTheChoicesAndTheDefault) {
  CLI::App app("test");
  std::string criterion = "tr-proj";
  AddChoice(&app, "--criterion", criterion, "the selection criterion", {"tr-proj", "tr-heu"});
  EXPECT_THAT(app.help(), HasSubstr("--criterion TEXT:{tr-proj,tr-heu}=tr-proj"));
  EXPECT_THAT(app.help(), HasSubstr("the selection criterion"));
}

TEST(AddChoice, AListedValueIsTakenAnyOtherIsRefusedNamingTheFlag) {
  CLI::App app("test");
  std::string criterion = "tr-proj";
  AddChoice(&app, "--criterion", criterion, "", {"tr-proj", "tr-heu"});
  EXPECT_EQ(Parse(app, {"--criterion", "tr-heu"}), "");
  EXPECT_EQ(criterion, "tr-heu");
  app.clear();
  EXPECT_EQ(Parse(app, {"--criterion", "tr-opt"}), "--criterion: tr-opt not in {tr-proj,tr-heu}");
}

TEST(AddChoice, NumericChoices) {
  CLI::App app("test");
  int neighbours = 2;
  AddChoice(&app, "--neighbours", neighbours, "", {1, 2, 5});
  EXPECT_THAT(app.help(), HasSubstr("--neighbours INT:{1,2,5}=2"));
  EXPECT_EQ(Parse(app, {"--neighbours", "5"}), "");
  EXPECT_EQ(neighbours, 5);
  app.clear();
  EXPECT_EQ(Parse(app, {"--neighbours", "3"}), "--neighbours: 3 not in {1,2,5}");
}

TEST(AddChoices, EveryItemOfTheCommaSeparatedListMustBeAChoice) {
  CLI::App app("test");
  std::vector<std::string> rules;
  AddChoices(&app, "--absorbing", rules, "", {"none", "best", "eco-r"});
  EXPECT_THAT(app.help(), HasSubstr("--absorbing TEXT:{none,best,eco-r} ..."));
  EXPECT_EQ(Parse(app, {"--absorbing", "best,eco-r"}), "");
  EXPECT_EQ(rules, (std::vector<std::string>{"best", "eco-r"}));
  app.clear();
  rules.clear();
  EXPECT_EQ(Parse(app, {"--absorbing", "best,authors"}),
            "--absorbing: authors not in {none,best,eco-r}");
}

}  // namespace
}  // namespace crirl::cli
