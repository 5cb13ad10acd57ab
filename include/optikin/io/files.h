// Writing a small output file whole or not at all (docs/errors.md: outputs are never half-true).
#pragma once

#include <string>

namespace optikin::io {

// Writes `text` to `path` through a temporary file in the same folder renamed into place: a
// reader, or a run killed half-way, never sees a half-written file. Throws IoError naming the
// file (a failed write says "disk full?") and leaves no temporary file behind.
void WriteFileWhole(const std::string& path, const std::string& text);

}  // namespace optikin::io
