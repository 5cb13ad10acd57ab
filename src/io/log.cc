#include "optikin/io/log.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "optikin/core/error.h"
#include "optikin/io/png.h"
#include "text.h"
#include "yaml_util.h"

namespace optikin::io {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream ss(line);
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

std::string Trim(const std::string& s) {
  const std::size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const std::size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

TimestampNs ParseTimestamp(const std::string& file, int line, const std::string& cell) {
  const std::string c = Trim(cell);
  if (c.empty() || c.find_first_not_of("0123456789") != std::string::npos || c.size() > 19)
    throw InputError(file, "line " + std::to_string(line),
                     "expected a time stamp in integer nanoseconds, got '" + c + "'");
  return std::stoll(c);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream ss(text);
  std::string l;
  while (std::getline(ss, l)) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(l);
  }
  return lines;
}

// A text whose last line has no line end was cut short (a recorder that lost power mid-write):
// its last line may hold half a number that still reads as one.
bool LastLineCut(const std::string& text) { return !text.empty() && text.back() != '\n'; }

std::string CutLineWarning(const std::string& file, std::size_t line) {
  return file + ": line " + std::to_string(line) +
         " has no line end: the file was cut short there; that line is ignored";
}

void CheckIncreasing(const std::string& file, int line, TimestampNs prev, TimestampNs t,
                     bool first) {
  if (first) return;
  if (t == prev)
    throw InputError(file, "line " + std::to_string(line),
                     "duplicate time stamp " + std::to_string(t));
  if (t < prev)
    throw InputError(
        file, "line " + std::to_string(line),
        "time stamps must increase: " + std::to_string(t) + " after " + std::to_string(prev));
}

}  // namespace

std::vector<CameraFrame> ParseCameraIndex(const std::string& text, const std::string& path,
                                          std::vector<std::string>* warnings) {
  const std::vector<std::string> lines = Lines(text);
  if (lines.empty() || Trim(lines[0]).rfind("#", 0) != 0)
    throw InputError(path, "line 1", "expected the header `#timestamp [ns],filename`");
  const auto header = SplitCsv(lines[0]);
  if (header.size() != 2 || Trim(header[1]) != "filename")
    throw InputError(path, "line 1",
                     "expected the header `#timestamp [ns],filename`, got `" + lines[0] + "`");
  std::vector<CameraFrame> frames;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const int ln = int(i + 1);
    if (Trim(lines[i]).empty()) continue;
    try {
      const auto cells = SplitCsv(lines[i]);
      if (cells.size() != 2)
        throw InputError(
            path, "line " + std::to_string(ln),
            "expected 2 columns (timestamp, filename), got " + std::to_string(cells.size()));
      CameraFrame f;
      f.timestamp_ns = ParseTimestamp(path, ln, cells[0]);
      f.filename = Trim(cells[1]);
      if (f.filename.empty() || f.filename.find("..") != std::string::npos ||
          f.filename[0] == '/' || f.filename.find('\0') != std::string::npos)
        throw InputError(path, "line " + std::to_string(ln),
                         "expected a file name inside cam0/data/, got '" + f.filename + "'");
      CheckIncreasing(path, ln, frames.empty() ? 0 : frames.back().timestamp_ns, f.timestamp_ns,
                      frames.empty());
      frames.push_back(f);
    } catch (const InputError&) {
      // A last line cut short is no error: the frames before it are the log. (One that still
      // reads is kept: its image file decides, and a cut name has none.)
      if (i + 1 != lines.size() || !LastLineCut(text)) throw;
      if (warnings) warnings->push_back(CutLineWarning(path, i + 1));
    }
  }
  return frames;
}

std::vector<CameraFrame> ReadCameraIndex(const std::string& path,
                                         std::vector<std::string>* warnings) {
  return ParseCameraIndex(internal::ReadFile(path), path, warnings);
}

void WriteCameraIndex(const std::string& path, const std::vector<CameraFrame>& frames) {
  std::string s = "#timestamp [ns],filename\n";
  for (const auto& f : frames) s += std::to_string(f.timestamp_ns) + "," + f.filename + "\n";
  internal::WriteFileAtomic(path, s);
}

JointTable ParseJointTable(const std::string& text, const std::string& path,
                           std::vector<std::string>* warnings) {
  const std::vector<std::string> lines = Lines(text);
  if (lines.empty() || Trim(lines[0]).rfind("#", 0) != 0)
    throw InputError(path, "line 1", "expected the header `#timestamp [ns],<joint>,...`");
  JointTable t;
  const auto header = SplitCsv(lines[0]);
  for (std::size_t c = 1; c < header.size(); ++c) {
    const std::string name = Trim(header[c]);
    if (name.empty())
      throw InputError(path, "line 1", "column " + std::to_string(c + 1) + " has no joint name");
    for (const auto& n : t.joints)
      if (n == name) throw InputError(path, "line 1", "joint `" + name + "` appears twice");
    t.joints.push_back(name);
  }
  if (t.joints.empty()) throw InputError(path, "line 1", "expected at least one joint column");
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const int ln = int(i + 1);
    if (Trim(lines[i]).empty()) continue;
    if (i + 1 == lines.size() && LastLineCut(text)) {
      // Cut short: even a line that reads may end in half a number ("0.2" of "0.21").
      if (warnings) warnings->push_back(CutLineWarning(path, i + 1));
      break;
    }
    const auto cells = SplitCsv(lines[i]);
    if (cells.size() != header.size())
      throw InputError(path, "line " + std::to_string(ln),
                       "expected " + std::to_string(header.size()) + " columns, got " +
                           std::to_string(cells.size()));
    const TimestampNs ts = ParseTimestamp(path, ln, cells[0]);
    CheckIncreasing(path, ln, t.timestamps_ns.empty() ? 0 : t.timestamps_ns.back(), ts,
                    t.timestamps_ns.empty());
    std::vector<double> row;
    for (std::size_t c = 1; c < cells.size(); ++c) {
      const std::string cell = Trim(cells[c]);
      double v = JointTable::kEmpty;
      if (!cell.empty() && !internal::ParseFiniteDouble(cell, &v))
        throw InputError(path, "line " + std::to_string(ln) + ", column `" + t.joints[c - 1] + "`",
                         "expected a finite number or an empty cell, got '" + cell + "'");
      row.push_back(v);
    }
    t.timestamps_ns.push_back(ts);
    t.rows.push_back(std::move(row));
  }
  return t;
}

JointTable ReadJointTable(const std::string& path, std::vector<std::string>* warnings) {
  return ParseJointTable(internal::ReadFile(path), path, warnings);
}

void WriteJointTable(const std::string& path, const JointTable& table) {
  std::string s = "#timestamp [ns]";
  for (const auto& j : table.joints) s += "," + j;
  s += "\n";
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    s += std::to_string(table.timestamps_ns[i]);
    for (double v : table.rows[i])
      s += "," + (std::isnan(v) ? std::string() : internal::FormatDouble(v));
    s += "\n";
  }
  internal::WriteFileAtomic(path, s);
}

Log ReadLog(const std::string& dir) {
  if (!fs::is_directory(dir)) throw IoError(dir + ": not a log folder (no such directory)");
  Log log;
  log.dir = dir;
  const std::string index = dir + "/cam0/data.csv";
  if (!fs::exists(index)) throw InputError(index, "", "missing: a log needs cam0/data.csv");
  log.frames = ReadCameraIndex(index, &log.warnings);
  // An index with only its header is no log to run: an error, never an empty run that looks done.
  if (log.frames.empty())
    throw InputError(index, "", "at least one frame (it lists none: an empty log)");
  // A frame whose image is missing stays in the log: replaying it, it is skipped and reported
  // (a recorder drops frames; the others are still worth estimating).
  std::vector<std::string> missing;
  for (std::size_t i = 0; i < log.frames.size(); ++i)
    if (!fs::exists(log.ImagePath(i))) {
      log.frames[i].missing = true;
      missing.push_back(log.frames[i].filename);
    }
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < std::min<std::size_t>(3, missing.size()); ++i)
      list += (i ? ", " : "") + missing[i];
    log.warnings.push_back(index + ": " + std::to_string(missing.size()) + " of " +
                           std::to_string(log.frames.size()) +
                           " image file(s) missing from cam0/data/ (" + list +
                           (missing.size() > 3 ? ", ..." : "") + "): those frames are skipped");
  }
  if (fs::exists(dir + "/reference/data.csv"))
    log.reference = ReadJointTable(dir + "/reference/data.csv", &log.warnings);
  if (fs::exists(dir + "/reference/sensors.yaml"))
    log.reference_sigma = ReadReferenceSigma(dir + "/reference/sensors.yaml");
  if (fs::exists(dir + "/truth/data.csv"))
    log.truth = ReadJointTable(dir + "/truth/data.csv", &log.warnings);
  if (fs::exists(dir + "/camera.yaml")) log.camera_file = dir + "/camera.yaml";
  if (fs::exists(dir + "/rover.yaml")) log.rover_file = dir + "/rover.yaml";
  return log;
}

std::map<std::string, double> ReadReferenceSigma(const std::string& path) {
  return ParseReferenceSigma(internal::ReadFile(path), path);
}

std::map<std::string, double> ParseReferenceSigma(const std::string& text,
                                                  const std::string& path) {
  return internal::GuardYaml(path, [&] {
    const internal::YamlCtx ctx{path};
    const YAML::Node root = internal::LoadYaml(text, path);
    const YAML::Node sensors = internal::Require(ctx, root, "", {"sensors"});
    if (!sensors.IsMap())
      throw InputError(path, internal::At("sensors", sensors),
                       "expected a map of joint: {sigma: ...}");
    std::map<std::string, double> out;
    for (const auto& kv : sensors) {
      const std::string joint = internal::AsString(ctx, kv.first, "sensors");
      const std::string key = "sensors." + joint;
      if (!kv.second.IsMap())
        throw InputError(path, internal::At(key, kv.second), "expected a map with `sigma`");
      std::string found;
      const YAML::Node s = internal::Require(ctx, kv.second, key, {"sigma"}, &found);
      const double sigma = internal::AsDouble(ctx, s, found);
      if (!(sigma > 0) || !std::isfinite(sigma))
        throw InputError(path, internal::At(found, s),
                         "expected a positive, finite standard deviation [rad or m], got " +
                             s.as<std::string>());
      out[joint] = sigma;
    }
    return out;
  });
}

void WriteReferenceSensors(const std::string& path,
                           const std::map<std::string, ReferenceSensor>& sensors) {
  std::ostringstream o;
  o.precision(10);
  o << "# The reference sensors' noise: one standard deviation per joint [rad, m] "
       "(docs/log-format.md).\nsensors:\n";
  for (const auto& [joint, s] : sensors) {
    o << "  " << joint << ": {sigma: " << s.sigma;
    if (s.rate_hz > 0) o << ", rate_hz: " << s.rate_hz;
    o << "}\n";
  }
  internal::WriteFileAtomic(path, o.str());
}

void WriteImage(const std::string& path, const Image& image) {
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<int> params;
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".jpg" || ext == ".jpeg") params = {cv::IMWRITE_JPEG_QUALITY, 95};
  if (ext == ".png") params = {cv::IMWRITE_PNG_COMPRESSION, 1};
  const std::string tmp = path + ".tmp" + ext;
  bool ok = false;
  try {
    ok = cv::imwrite(tmp, bgr, params);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw IoError(path + ": cannot write the image");
  }
}

Image ReadImage(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(path + ": missing (no such image file)");
  if (!fs::is_regular_file(path, ec)) throw IoError(path + ": not an image file (a directory?)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open the image file (permissions?)");
  std::vector<std::uint8_t> bytes;
  in.seekg(0, std::ios::end);
  const std::streamoff n = in.tellg();
  in.seekg(0, std::ios::beg);
  constexpr std::streamoff kMaxImageFile = std::streamoff(1) << 30;
  if (n > kMaxImageFile)
    throw IoError(path + ": " + std::to_string(n >> 20) +
                  " MiB is too large for an image file (at most 1024 MiB)");
  if (n > 0) {
    bytes.resize(std::size_t(n));
    in.read(reinterpret_cast<char*>(bytes.data()), n);
  }
  const std::string unreadable =
      path + ": cannot read the image (corrupt, cut short or not an image)";
  if (!in || n <= 0) throw IoError(unreadable);
  Image im;
  if (DecodePngFast(bytes.data(), bytes.size(), &im)) return im;
  // Everything else (JPEG, the PNGs the fast decoder leaves, damaged files): OpenCV.
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    bgr = cv::Mat();
  }
  if (bgr.empty()) throw IoError(unreadable);
  im.width = bgr.cols;
  im.height = bgr.rows;
  im.rgb.resize(std::size_t(bgr.total()) * 3);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, im.rgb.data());  // converted in place: no copy
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return im;
}

std::vector<double> InterpolateJoints(const JointTable& table,
                                      const std::vector<std::string>& names, TimestampNs t) {
  std::vector<double> q(names.size(), std::nan(""));
  const auto& ts = table.timestamps_ns;
  const long first_at_or_after = long(std::lower_bound(ts.begin(), ts.end(), t) - ts.begin());
  for (std::size_t j = 0; j < names.size(); ++j) {
    const auto it = std::find(table.joints.begin(), table.joints.end(), names[j]);
    if (it == table.joints.end()) continue;
    const std::size_t c = std::size_t(it - table.joints.begin());
    // The readings either side of t: a binary search, then past empty cells.
    long before = -1, after = -1;
    for (long i = first_at_or_after; i < long(ts.size()); ++i)
      if (!std::isnan(table.rows[std::size_t(i)][c])) {
        after = i;
        break;
      }
    if (after >= 0 && ts[std::size_t(after)] == t) before = after;
    for (long i = first_at_or_after - 1; before < 0 && i >= 0; --i)
      if (!std::isnan(table.rows[std::size_t(i)][c])) before = i;
    if (before < 0 && after < 0) continue;
    if (before < 0) before = after;
    if (after < 0) after = before;
    const double t0 = double(ts[std::size_t(before)]), t1 = double(ts[std::size_t(after)]);
    const double v0 = table.rows[std::size_t(before)][c], v1 = table.rows[std::size_t(after)][c];
    q[j] = t1 > t0 ? v0 + (v1 - v0) * (double(t) - t0) / (t1 - t0) : v0;
  }
  return q;
}

Image Log::ReadFrame(std::size_t i) const {
  return images ? images->Read(frames[i]) : ReadImage(ImagePath(i));
}

std::string Log::FrameName(std::size_t i) const {
  return images ? images->Name(frames[i]) : ImagePath(i);
}

}  // namespace optikin::io
