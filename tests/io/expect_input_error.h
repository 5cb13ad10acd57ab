// Shared by the io tests: `f` must throw an InputError whose message holds every one of `says`.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <initializer_list>
#include <string>

#include "optikin/core/error.h"

namespace optikin::io::test_util {

inline void ExpectInputError(const std::function<void()>& f,
                             std::initializer_list<const char*> says) {
  try {
    f();
    FAIL() << "no error";
  } catch (const InputError& e) {
    for (const char* s : says)
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();
  }
}

}  // namespace optikin::io::test_util
