// A flag whose value must be one of a few choices, or a list of them: the
// one way the command groups declare one (CLI11 IsMember check).
#ifndef CRIRL_CLIENT_CLI_CHOICE_FLAG_H_
#define CRIRL_CLIENT_CLI_CHOICE_FLAG_H_

#include <initializer_list>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace crirl::cli {

// add_option(name, value, help) with its default shown and `choices` the
// only values accepted.
template <typename T, typename Choice>
CLI::Option* AddChoice(CLI::App* app, const std::string& name, T& value, const std::string& help,
                       std::initializer_list<Choice> choices) {
  return app->add_option(name, value, help)
      ->capture_default_str()
      ->check(CLI::IsMember(std::vector<Choice>(choices)));
}

// A comma-separated list of choices (--absorbing best,eco-r): add_option
// with ',' as the delimiter and every item one of `choices`.
template <typename T, typename Choice>
CLI::Option* AddChoices(CLI::App* app, const std::string& name, std::vector<T>& values,
                        const std::string& help, std::initializer_list<Choice> choices) {
  return app->add_option(name, values, help)
      ->delimiter(',')
      ->check(CLI::IsMember(std::vector<Choice>(choices)));
}

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_CHOICE_FLAG_H_
