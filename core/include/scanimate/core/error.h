#pragma once
// Error policy (the whole project follows it):
//  - Bugs (broken invariants inside the code) are asserted.
//  - Bad input (files, configs, command lines) and failing hardware are
//    reported as an InputError whose message names the file, key, line or
//    element at fault. Libraries throw it; executables and daemons catch it at
//    their boundary, log that one line and return a non-zero exit code (a
//    daemon keeps running where it can). Nothing turns bad input into NaN or
//    a silently wrong result.
#include <stdexcept>
#include <string>

namespace scanimate {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace scanimate
