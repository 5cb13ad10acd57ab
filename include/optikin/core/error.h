// Errors thrown by the optikin library. Library code never exits the process: it throws one of
// these, and the command-line tool maps the class to an exit code (docs/errors.md).
#pragma once

#include <stdexcept>
#include <string>

namespace optikin {

// Exit codes of the `optikin` tool, one per error class. Stable: scripts may depend on them.
enum class ErrorCode : int {
  kUsage = 2,          // bad command-line arguments
  kInput = 3,          // a malformed or inconsistent input file
  kUnsupported = 4,    // a valid request the library cannot serve (e.g. a model a format lacks)
  kIo = 5,             // a file that cannot be opened, read or written
  kInternal = 70,      // a bug: an invariant of optikin itself was broken
  kInterrupted = 130,  // stopped by Ctrl-C (SIGINT) after writing what was computed
};

// Short lower-case name of an error class ("usage", "input", ...), for messages and docs.
const char* ErrorCodeName(ErrorCode code);

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }

 private:
  ErrorCode code_;
};

// A malformed input file. The message names the file, where in it (a key path such as
// `cam0.intrinsics`, or `line 12`) and what was expected there, e.g.
//   calib/cam.yaml: camera_matrix: expected a 3x3 matrix, got 2x3
class InputError : public Error {
 public:
  InputError(const std::string& file, const std::string& where, const std::string& expected)
      : Error(ErrorCode::kInput, Format(file, where, expected)), file_(file), where_(where) {}
  const std::string& file() const { return file_; }
  const std::string& where() const { return where_; }

 private:
  static std::string Format(const std::string& file, const std::string& where,
                            const std::string& expected) {
    std::string m = file.empty() ? std::string("<input>") : file;
    if (!where.empty()) m += ": " + where;
    return m + ": " + expected;
  }
  std::string file_;
  std::string where_;
};

class IoError : public Error {
 public:
  explicit IoError(const std::string& message) : Error(ErrorCode::kIo, message) {}
};

class UsageError : public Error {
 public:
  explicit UsageError(const std::string& message) : Error(ErrorCode::kUsage, message) {}
};

class UnsupportedError : public Error {
 public:
  explicit UnsupportedError(const std::string& message) : Error(ErrorCode::kUnsupported, message) {}
};

}  // namespace optikin
