#pragma once
// Checks every subcommand applies to what a user types, so that a bad value
// is refused with one line naming the option, before any work starts:
// numbers must be finite and in range, counts are bounded, and a choice lists
// the accepted names (not CLI11's internals).
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace scanimate::app {

// A floating-point value in [min, max]: refuses "nan", "inf" and values a
// double cannot hold ("1e400 is out of range").
CLI::Validator FiniteNumber(double min = std::numeric_limits<double>::lowest(),
                            double max = std::numeric_limits<double>::max());

// An integer count in [min, max] ("--threads: 100000 is above the maximum 1024").
CLI::Validator BoundedCount(long long min, long long max);

// A value from a fixed list of names (case-insensitive), each mapped onto an
// enum: "--method: 'quick' is not one of fast, direct".
template <typename Enum>
CLI::Option* AddChoice(CLI::App* command, const std::string& name, Enum& value,
                       std::vector<std::pair<std::string, Enum>> choices,
                       const std::string& description);

// The most threads a user may ask for: far above any studio machine's cores,
// far below what would exhaust the process (`--threads 100000` once hung).
constexpr long long kMaxThreads = 256;

// ---------------------------------------------------------------------------

namespace internal {
// "a, b, c" from the choice names; the index of `text` among them or -1.
std::string JoinNames(const std::vector<std::string>& names);
int FindName(const std::vector<std::string>& names, const std::string& text);
}  // namespace internal

template <typename Enum>
CLI::Option* AddChoice(CLI::App* command, const std::string& name, Enum& value,
                       std::vector<std::pair<std::string, Enum>> choices,
                       const std::string& description) {
  std::vector<std::string> names;
  for (const auto& choice : choices) names.push_back(choice.first);
  auto* option = command->add_option_function<std::string>(
      name,
      [&value, choices, names](const std::string& text) {
        value = choices[static_cast<std::size_t>(internal::FindName(names, text))].second;
      },
      description);
  option->check(CLI::Validator(
      [names](std::string& text) -> std::string {
        if (internal::FindName(names, text) >= 0) return "";
        return "'" + text + "' is not one of " + internal::JoinNames(names);
      },
      "", "choice"));
  std::string choice_text;
  for (const auto& n : names) choice_text += (choice_text.empty() ? "" : "|") + n;
  option->option_text(choice_text);
  return option;
}

}  // namespace scanimate::app
