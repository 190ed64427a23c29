#pragma once
// The message of the InputError that `action` throws; fails the test when it
// throws none.
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "scanimate/core/error.h"

namespace scanimate::test_support {

inline std::string InputErrorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const InputError& error) {
    return error.what();
  }
  ADD_FAILURE() << "no InputError thrown";
  return "";
}

}  // namespace scanimate::test_support
