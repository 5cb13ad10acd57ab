// Internal helpers of the io layer: reading whole files, number formatting and parsing.
#pragma once

#include <string>
#include <vector>

namespace optikin::io::internal {

// Reads a whole file; throws IoError naming it when it cannot be opened or read.
std::string ReadFile(const std::string& path);
// Writes `text` to `path` through a temporary file in the same folder renamed into place, so a
// reader never sees a half-written file. Throws IoError.
void WriteFileAtomic(const std::string& path, const std::string& text);

// Shortest decimal that reads back to the same double ("%.17g" trimmed).
std::string FormatDouble(double v);
std::string FormatList(const std::vector<double>& values);  // "[a, b, c]"

// Parses a whole string as a finite double; false on junk, empty, NaN or inf.
bool ParseFiniteDouble(const std::string& s, double* v);

}  // namespace optikin::io::internal
