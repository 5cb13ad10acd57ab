// Shared by the libFuzzer targets in this folder (docs/development.md, "Fuzzing").
//
// Each target feeds one input to optikin's parsers. The first byte chooses which parser (or which
// format) and the rest is the file's text, so one target covers a family of parsers and its
// corpus files stay readable (`o%YAML:1.0 ...` is an OpenCV file for the camera target).
//
// The contract checked: a parser either returns or throws optikin::Error. Any other exception
// (from yaml-cpp, nlohmann-json, the standard library), a crash, a hang or a sanitizer report is
// a bug, and so is a value that reads but does not write back and read again. Violations abort
// with a message, which libFuzzer records as a crash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace optikin::fuzz {

struct Input {
  char selector = 0;  // the first byte
  std::string text;   // the rest
};

inline bool Split(const std::uint8_t* data, std::size_t size, Input* in) {
  if (size < 1) return false;
  in->selector = char(data[0]);
  in->text.assign(reinterpret_cast<const char*>(data + 1), size - 1);
  return true;
}

[[noreturn]] inline void Fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "optikin fuzz: %s: %s\n", what, detail.c_str());
  std::abort();
}

}  // namespace optikin::fuzz
