#include "cli_checks.h"

#include <strings.h>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

namespace scanimate::app {

CLI::Validator FiniteNumber(double min, double max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        const char* begin = text.c_str();
        char* end = nullptr;
        errno = 0;
        const double value = std::strtod(begin, &end);
        if (end == begin || *end != '\0') return "'" + text + "' is not a number";
        if (std::isnan(value)) return "'" + text + "' is not a number (NaN is refused)";
        if (std::isinf(value)) {
          return errno == ERANGE ? "'" + text + "' is out of range for a double"
                                 : "'" + text + "' is infinite (a finite number is needed)";
        }
        if (value < min) return fmt::format("{} is below the minimum {}", text, min);
        if (value > max) return fmt::format("{} is above the maximum {}", text, max);
        return "";
      },
      "", "finite number");
}

CLI::Validator BoundedCount(long long min, long long max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        const char* begin = text.c_str();
        char* end = nullptr;
        errno = 0;
        const long long value = std::strtoll(begin, &end, 10);
        if (end == begin || *end != '\0') return "'" + text + "' is not a whole number";
        if (errno == ERANGE || value > max) {
          return fmt::format("{} is above the maximum {}", text, max);
        }
        if (value < min) return fmt::format("{} is below the minimum {}", text, min);
        return "";
      },
      "", "count");
}

namespace internal {

std::string JoinNames(const std::vector<std::string>& names) {
  std::string joined;
  for (const auto& name : names) joined += (joined.empty() ? "" : ", ") + name;
  return joined;
}

int FindName(const std::vector<std::string>& names, const std::string& text) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (strcasecmp(names[i].c_str(), text.c_str()) == 0) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace internal
}  // namespace scanimate::app
