#include "optikin/bag/messages.h"

#include <ros/serialization.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/JointState.h>

#include <cctype>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bytes.h"
#include "optikin/core/error.h"
#include "optikin/io/png.h"

namespace optikin::bag {
namespace {

// ROS 2's CDR (XCDR1): a 4-byte encapsulation header (its second byte 0 big-endian, 1
// little-endian), then each primitive aligned to its size counted from after that header.
class Cdr {
 public:
  Cdr(const std::uint8_t* data, std::size_t size, const std::string& where) : c_(data, size) {
    if (size < 4) throw InputError(where, "CDR header", "4 bytes of encapsulation header");
    const std::uint8_t kind = data[1];
    if (data[0] != 0 || kind > 1)
      throw InputError(
          where, "CDR header",
          "plain CDR (encapsulation 0x0000 or 0x0001), got 0x" + Hex(data[0]) + Hex(kind));
    big_endian_ = kind == 0;
    c_.Skip(4);
  }
  template <typename T>
  T Prim() {
    Align(sizeof(T));
    T v = c_.Get<T>();
    if (big_endian_) {
      std::uint8_t b[sizeof(T)];
      std::memcpy(b, &v, sizeof(T));
      for (std::size_t k = 0; k < sizeof(T) / 2; ++k) std::swap(b[k], b[sizeof(T) - 1 - k]);
      std::memcpy(&v, b, sizeof(T));
    }
    return v;
  }
  std::uint32_t Count(std::size_t element_size) {
    const std::uint32_t n = Prim<std::uint32_t>();
    if (element_size > 0 && n > c_.left() / element_size)
      throw Truncated("a sequence of " + std::to_string(n) + " longer than the message");
    return n;
  }
  std::string Str() {
    const std::uint32_t n = Count(1);
    std::string s(reinterpret_cast<const char*>(c_.here()), n);
    c_.Skip(n);
    if (!s.empty() && s.back() == '\0') s.pop_back();
    return s;
  }
  // A sequence<uint8> where it lies, without copying it.
  void View(const std::uint8_t** p, std::size_t* n) {
    const std::uint32_t k = Count(1);
    *p = c_.here();
    *n = k;
    c_.Skip(k);
  }
  std::vector<double> Doubles() {
    const std::uint32_t n = Count(8);
    std::vector<double> d(n);
    for (double& x : d) x = Prim<double>();
    return d;
  }
  TimestampNs Header() {
    const std::int32_t sec = Prim<std::int32_t>();
    const std::uint32_t nsec = Prim<std::uint32_t>();
    Str();  // frame_id
    return StampNs(sec, nsec);
  }

 private:
  static std::string Hex(std::uint8_t b) {
    char s[3];
    std::snprintf(s, sizeof(s), "%02x", b);
    return s;
  }
  void Align(std::size_t n) {
    const std::size_t off = c_.at() - 4;
    c_.Skip((n - off % n) % n);
  }
  Cursor c_;
  bool big_endian_ = false;
};

// A ROS 1 header's stamp: seq, then the stamp's seconds and nanoseconds (frame_id left unread).
TimestampNs Ros1HeaderStamp(Cursor& c) {
  c.U32();  // seq
  const std::uint32_t sec = c.U32(), nsec = c.U32();
  return StampNs(sec, nsec);
}

template <typename Msg>
Msg Ros1(const std::uint8_t* data, std::size_t size, const std::string& where, const char* type) {
  Msg m;
  try {
    ros::serialization::IStream s(const_cast<std::uint8_t*>(data), std::uint32_t(size));
    ros::serialization::deserialize(s, m);
  } catch (const std::exception& e) {
    throw InputError(where, type, std::string("a ROS 1 ") + type + " message (" + e.what() + ")");
  }
  return m;
}

TimestampNs Ros1Stamp(const ros::Time& t) { return StampNs(t.sec, t.nsec); }

template <typename F>
auto Guard(const std::string& where, const char* type, F f) -> decltype(f()) {
  try {
    return f();
  } catch (const Truncated& e) {
    throw InputError(where, type, std::string("a CDR ") + type + " message (" + e.what() + ")");
  }
}

}  // namespace

MessageKind KindOfType(const std::string& type) {
  std::string t = type;
  const std::size_t msg = t.find("/msg/");
  if (msg != std::string::npos) t.erase(msg, 4);
  if (t == "sensor_msgs/Image") return MessageKind::kImage;
  if (t == "sensor_msgs/CompressedImage") return MessageKind::kCompressedImage;
  if (t == "sensor_msgs/CameraInfo") return MessageKind::kCameraInfo;
  if (t == "sensor_msgs/JointState") return MessageKind::kJointState;
  return MessageKind::kOther;
}

ImageMessage DecodeImage(const std::uint8_t* data, std::size_t size, Serialization s,
                         MessageKind kind, const std::string& where) {
  ImageMessage m;
  m.compressed = kind == MessageKind::kCompressedImage;
  if (s == Serialization::kRos1) {
    // Read in place, as CDR images are: sensor_msgs would copy a frame's megabytes into its
    // vector (5% of replay's rate, tools/bench/bag_bench.py). The layout is sensor_msgs':
    // header (seq, stamp, frame_id), then the fields below, each string and array with a u32
    // length first.
    try {
      Cursor c(data, size);
      m.stamp_ns = Ros1HeaderStamp(c);
      c.String32();  // frame_id
      if (m.compressed) {
        m.format = c.String32();
      } else {
        m.height = c.U32();
        m.width = c.U32();
        m.encoding = c.String32();
        m.big_endian = c.U8() != 0;
        m.step = c.U32();
      }
      const std::uint32_t n = c.U32();
      c.Need(n);
      m.bytes = c.here();
      m.size = n;
    } catch (const Truncated& e) {
      const char* type = m.compressed ? "CompressedImage" : "Image";
      throw InputError(where, type, std::string("a ROS 1 ") + type + " message (" + e.what() + ")");
    }
    return m;
  }
  return Guard(where, m.compressed ? "CompressedImage" : "Image", [&] {
    Cdr c(data, size, where);
    m.stamp_ns = c.Header();
    if (m.compressed) {
      m.format = c.Str();
      c.View(&m.bytes, &m.size);
      return std::move(m);
    }
    m.height = c.Prim<std::uint32_t>();
    m.width = c.Prim<std::uint32_t>();
    m.encoding = c.Str();
    m.big_endian = c.Prim<std::uint8_t>() != 0;
    m.step = c.Prim<std::uint32_t>();
    c.View(&m.bytes, &m.size);
    return std::move(m);
  });
}

CameraInfoMessage DecodeCameraInfo(const std::uint8_t* data, std::size_t size, Serialization s,
                                   const std::string& where) {
  CameraInfoMessage m;
  if (s == Serialization::kRos1) {
    auto r = Ros1<sensor_msgs::CameraInfo>(data, size, where, "CameraInfo");
    m.stamp_ns = Ros1Stamp(r.header.stamp);
    m.height = r.height;
    m.width = r.width;
    m.distortion_model = r.distortion_model;
    m.d = r.D;
    for (int k = 0; k < 9; ++k) m.k[std::size_t(k)] = r.K[std::size_t(k)];
    return m;
  }
  return Guard(where, "CameraInfo", [&] {
    Cdr c(data, size, where);
    m.stamp_ns = c.Header();
    m.height = c.Prim<std::uint32_t>();
    m.width = c.Prim<std::uint32_t>();
    m.distortion_model = c.Str();
    m.d = c.Doubles();
    for (double& x : m.k) x = c.Prim<double>();
    return m;
  });
}

JointStateMessage DecodeJointState(const std::uint8_t* data, std::size_t size, Serialization s,
                                   const std::string& where) {
  JointStateMessage m;
  if (s == Serialization::kRos1) {
    auto r = Ros1<sensor_msgs::JointState>(data, size, where, "JointState");
    m.stamp_ns = Ros1Stamp(r.header.stamp);
    m.name = r.name;
    m.position = r.position;
    return m;
  }
  return Guard(where, "JointState", [&] {
    Cdr c(data, size, where);
    m.stamp_ns = c.Header();
    const std::uint32_t n = c.Count(4);
    for (std::uint32_t k = 0; k < n; ++k) m.name.push_back(c.Str());
    m.position = c.Doubles();
    return m;
  });
}

TimestampNs DecodeStamp(const std::uint8_t* data, std::size_t size, Serialization s,
                        const std::string& where) {
  if (s == Serialization::kRos1) {
    Cursor c(data, size);
    try {
      return Ros1HeaderStamp(c);
    } catch (const Truncated& e) {
      throw InputError(where, "header", std::string("a ROS 1 header (") + e.what() + ")");
    }
  }
  return Guard(where, "header", [&] {
    Cdr c(data, size, where);
    const std::int32_t sec = c.Prim<std::int32_t>();
    return StampNs(sec, c.Prim<std::uint32_t>());
  });
}

Image ToRgb(const ImageMessage& m, const std::string& where) {
  // The result written straight into the Image's buffer (no copy after the conversion).
  Image out;
  auto convert = [&out](const cv::Mat& src, int code) {
    out.width = src.cols;
    out.height = src.rows;
    out.rgb.resize(std::size_t(src.total()) * 3);
    cv::Mat rgb(src.rows, src.cols, CV_8UC3, out.rgb.data());
    if (code < 0)
      src.copyTo(rgb);
    else
      cv::cvtColor(src, rgb, code);
  };
  if (m.compressed) {
    std::string fmt = m.format;
    for (char& ch : fmt) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    if (!fmt.empty() && fmt.find("jpeg") == std::string::npos &&
        fmt.find("jpg") == std::string::npos && fmt.find("png") == std::string::npos)
      throw InputError(where, "format",
                       "a JPEG or PNG compressed image, got format '" + m.format + "'");
    if (fmt.find("compresseddepth") != std::string::npos)
      throw InputError(where, "format", "a camera image, got a depth image ('" + m.format + "')");
    // PNG through optikin's fast decoder first, as a log folder's frames are (the same pixels
    // as OpenCV's, io/png.h); the rest through OpenCV.
    Image fast;
    if (io::DecodePngFast(m.bytes, m.size, &fast)) return fast;
    const cv::Mat buf(1, int(m.size), CV_8U, const_cast<std::uint8_t*>(m.bytes));
    cv::Mat bgr;
    try {
      if (m.size > 0) bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      bgr.release();
    }
    if (bgr.empty()) throw InputError(where, "data", "a JPEG or PNG image that decodes");
    convert(bgr, cv::COLOR_BGR2RGB);
  } else {
    const std::string& e = m.encoding;
    int channels = 0, depth = CV_8U;
    if (e == "rgb8" || e == "bgr8" || e == "8UC3") channels = 3;
    if (e == "rgba8" || e == "bgra8" || e == "8UC4") channels = 4;
    if (e == "mono8" || e == "8UC1" || e.rfind("bayer_", 0) == 0) channels = 1;
    if (e == "mono16" || e == "16UC1") channels = 1, depth = CV_16U;
    const bool bayer16 =
        e.size() > 6 && e.rfind("bayer_", 0) == 0 && e.substr(e.size() - 2) == "16";
    if (bayer16) depth = CV_16U;
    if (channels == 0)
      throw InputError(where, "encoding",
                       "rgb8, bgr8, rgba8, bgra8, mono8, mono16 or bayer_rggb8/bggr8/gbrg8/grbg8, "
                       "got '" +
                           e + "'");
    const std::size_t bytes_per_px = std::size_t(channels) * (depth == CV_16U ? 2 : 1);
    if (m.width == 0 || m.height == 0 || m.width > 65536 || m.height > 65536 ||
        std::size_t(m.step) < std::size_t(m.width) * bytes_per_px ||
        m.size < std::size_t(m.step) * (m.height - 1) + std::size_t(m.width) * bytes_per_px)
      throw InputError(where, "data",
                       std::to_string(m.width) + " x " + std::to_string(m.height) + " " + e +
                           " pixels with a step of " + std::to_string(m.step) + " (" +
                           std::to_string(m.size) + " bytes given)");
    cv::Mat raw(int(m.height), int(m.width), CV_MAKETYPE(depth, channels),
                const_cast<std::uint8_t*>(m.bytes), m.step);
    cv::Mat eight;
    if (depth == CV_16U) {
      cv::Mat w = raw.clone();
      const bool swap = m.big_endian;
      if (swap)
        for (int v = 0; v < w.rows; ++v) {
          std::uint16_t* p = w.ptr<std::uint16_t>(v);
          for (int u = 0; u < w.cols; ++u) p[u] = std::uint16_t((p[u] >> 8) | (p[u] << 8));
        }
      w.convertTo(eight, CV_8U, 1.0 / 257.0);
    } else {
      eight = raw;
    }
    std::string base = e;
    if (bayer16) base = e.substr(0, e.size() - 2) + "8";
    // ROS names a Bayer pattern by its first two pixels, OpenCV by the second row's second and
    // third (cv_bridge's mapping).
    if (base == "bayer_rggb8")
      convert(eight, cv::COLOR_BayerBG2RGB);
    else if (base == "bayer_bggr8")
      convert(eight, cv::COLOR_BayerRG2RGB);
    else if (base == "bayer_gbrg8")
      convert(eight, cv::COLOR_BayerGR2RGB);
    else if (base == "bayer_grbg8")
      convert(eight, cv::COLOR_BayerGB2RGB);
    else if (base.rfind("bayer_", 0) == 0)
      throw InputError(where, "encoding",
                       "a Bayer pattern rggb, bggr, gbrg or grbg, got '" + e + "'");
    else if (e == "rgb8")
      convert(eight, -1);
    else if (e == "bgr8" || e == "8UC3")
      convert(eight, cv::COLOR_BGR2RGB);
    else if (e == "rgba8")
      convert(eight, cv::COLOR_RGBA2RGB);
    else if (e == "bgra8" || e == "8UC4")
      convert(eight, cv::COLOR_BGRA2RGB);
    else
      convert(eight, cv::COLOR_GRAY2RGB);
  }
  return out;
}

std::string CameraInfoYaml(const CameraInfoMessage& m, const std::string& camera_name) {
  auto list = [](const double* p, std::size_t n) {
    std::string s = "[";
    char b[40];
    for (std::size_t k = 0; k < n; ++k) {
      std::snprintf(b, sizeof(b), "%s%.17g", k ? ", " : "", p[k]);
      s += b;
    }
    return s + "]";
  };
  std::string y;
  y += "image_width: " + std::to_string(m.width) + "\n";
  y += "image_height: " + std::to_string(m.height) + "\n";
  y += "camera_name: \"" + camera_name + "\"\n";
  y += "camera_matrix: {rows: 3, cols: 3, data: " + list(m.k.data(), 9) + "}\n";
  y += "distortion_model: \"" +
       (m.distortion_model.empty() ? std::string("plumb_bob") : m.distortion_model) + "\"\n";
  y += "distortion_coefficients: {rows: 1, cols: " + std::to_string(m.d.size()) +
       ", data: " + list(m.d.data(), m.d.size()) + "}\n";
  return y;
}

}  // namespace optikin::bag
