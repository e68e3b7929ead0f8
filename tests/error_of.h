#pragma once
// Test helpers for error-text checks: the message of the trajaug::Error a call
// throws, and substring search.

#include <gtest/gtest.h>

#include <string>

#include "motion/error.h"

namespace trajaug::test_fixture {

// Runs `f`, expects trajaug::Error, returns its message ("" and a test
// failure when it does not throw).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected trajaug::Error";
  return "";
}

inline bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace trajaug::test_fixture
