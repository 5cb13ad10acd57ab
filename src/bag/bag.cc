#include "optikin/bag/bag.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "optikin/core/error.h"

namespace optikin::bag {
namespace {

namespace fs = std::filesystem;

std::string Ending(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  std::string e;
  for (const char c : ext) e += char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// The first bytes of a file, to tell a bag by its content when its name does not.
std::string Head(const std::string& path, std::size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return {};
  std::string s(n, '\0');
  s.resize(std::fread(&s[0], 1, n, f));
  std::fclose(f);
  return s;
}

}  // namespace

void Bag::Warn(const std::string& w) {
  if (std::find(warnings_.begin(), warnings_.end(), w) == warnings_.end()) warnings_.push_back(w);
}

bool IsBag(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    return fs::exists(fs::path(path) / "metadata.yaml", ec) &&
           !fs::exists(fs::path(path) / "cam0", ec);
  const std::string e = Ending(path);
  if (e == ".bag" || e == ".mcap" || e == ".db3") return true;
  if (!fs::is_regular_file(path, ec)) return false;
  const std::string h = Head(path, 16);
  return h.rfind("\x89MCAP", 0) == 0 || h.rfind("#ROSBAG V2.0", 0) == 0 ||
         h.rfind("SQLite format 3", 0) == 0;
}

std::unique_ptr<Bag> OpenBag(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(path + ": no such file or folder");
  if (fs::is_directory(path, ec)) return OpenRosbag2Sqlite(path);
  const std::string h = Head(path, 16);
  if (h.rfind("\x89MCAP", 0) == 0) return OpenMcap(path);
  if (h.rfind("#ROSBAG V2.0", 0) == 0) return OpenRos1Bag(path);
  if (h.rfind("SQLite format 3", 0) == 0) return OpenRosbag2Sqlite(path);
  const std::string e = Ending(path);
  const char* what = e == ".mcap"  ? "an MCAP file (it starts with \\x89MCAP0\\r\\n)"
                     : e == ".bag" ? "a ROS 1 bag (it starts with #ROSBAG V2.0)"
                     : e == ".db3" ? "a rosbag2 sqlite3 file (it starts with SQLite format 3)"
                                   : "a bag: ROS 1 (.bag), MCAP (.mcap) or rosbag2 sqlite3 (.db3)";
  throw InputError(path, h.empty() ? "" : "its first bytes",
                   h.empty() ? std::string("an empty file, expected ") + what : what);
}

}  // namespace optikin::bag
