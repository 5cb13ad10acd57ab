// Malformed and inconsistent calibration files: one clear error naming the file, the key (or
// line) and what was expected; never a crash, never a camera with garbage in it.
#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <sstream>

#include "optikin/core/error.h"
#include "optikin/io/camera_io.h"

namespace optikin::io {
namespace {

std::string Fixture(const std::string& name) {
  std::ifstream in(std::string(OPTIKIN_TEST_DATA_DIR) + "/cameras/" + name);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "fixture lacks '" << from << "'";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

struct BadFile {
  const char* label;
  std::string text;
  std::string source;             // file name shown in the message
  std::vector<std::string> says;  // fragments the message must contain
  std::string camera = "";
  friend void PrintTo(const BadFile& b, std::ostream* os) { *os << b.label; }
};

class BadCalibrationFile : public ::testing::TestWithParam<BadFile> {};

TEST_P(BadCalibrationFile, GivesOneClearInputError) {
  const BadFile& b = GetParam();
  CameraReadOptions o;
  o.camera_name = b.camera;
  try {
    ReadCameraFromString(b.text, b.source, o);
    FAIL() << b.label << ": read without error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind(b.source, 0), 0u) << "message must start with the file name: " << m;
    for (const std::string& s : b.says)
      EXPECT_NE(m.find(s), std::string::npos) << b.label << ": " << m;
  }
}

std::vector<BadFile> Cases() {
  const std::string cv = Fixture("opencv_fisheye.yaml");
  const std::string kb = Fixture("kalibr_camchain.yaml");
  const std::string ros = Fixture("ros_camera_info_equidistant.yaml");
  const std::string ba = Fixture("basalt_calibration.json");
  const std::string oc = Fixture("ocamcalib_calib_results.txt");
  const std::string f = "cam.yaml";
  return {
      {"opencv missing width",
       Replace(cv, "image_width: 1280\n", ""),
       f,
       {"image_width", "missing key"}},
      {"opencv 2x3 camera matrix",
       "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
       "   rows: 2\n   cols: 3\n   dt: d\n   data: [ 300., 0., 320., 0., 300., 240. ]\n"
       "distortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n"
       "   data: [ 0., 0., 0., 0. ]\n",
       f,
       {"camera_matrix", "expected a 3x3 matrix, got 2x3"}},
      {"opencv data count",
       Replace(cv, "0., 0., 1. ]", "0., 0. ]"),
       f,
       {"camera_matrix.data", "expected rows x cols = 9 values, got 8"}},
      {"opencv NaN",
       Replace(cv, "2.1000000000000001e-02", ".nan"),
       f,
       {"distortion_coefficients.data[0]", "finite number", "line 23"}},
      {"opencv negative focal",
       Replace(cv, "3.0050000000000000e+02", "-3.0050000000000000e+02"),
       f,
       {"camera_matrix", "positive"}},
      {"opencv text in matrix",
       Replace(cv, "5.1080000000000001e+02", "oops"),
       f,
       {"camera_matrix.data[5]", "'oops'"}},
      {"opencv fisheye with 5 coefficients",
       Replace(Replace(cv, "   rows: 4\n   cols: 1", "   rows: 5\n   cols: 1"),
               "-2.1000000000000001e-04 ]", "-2.1000000000000001e-04, 0. ]"),
       f,
       {"distortion_coefficients", "expected 4 coefficients"}},
      {"opencv bad fisheye flag",
       Replace(cv, "fisheye_model: 1", "fisheye_model: 2"),
       f,
       {"fisheye_model", "expected 0 or 1"}},
      {"opencv skew",
       Replace(cv, "3.0050000000000000e+02, 0.,", "3.0050000000000000e+02, 0.5,"),
       f,
       {"skew"}},
      {"opencv zero width",
       Replace(cv, "image_width: 1280", "image_width: 0"),
       f,
       {"image_width", "positive whole number"}},
      {"kalibr unknown model",
       Replace(kb, "camera_model: pinhole", "camera_model: fov-cam"),
       f,
       {"cam0.camera_model", "unknown camera model 'fov-cam'"}},
      {"kalibr short intrinsics",
       Replace(kb, "[300.5, 300.25, 641.2, 510.8]", "[300.5, 300.25, 641.2]"),
       f,
       {"cam0.intrinsics", "expected 4 values (fu, fv, pu, pv), got 3"}},
      {"kalibr ds with radtan",
       Replace(kb, "  distortion_model: none\n  intrinsics: [-0.2",
               "  distortion_model: radtan\n  intrinsics: [-0.2"),
       f,
       {"cam1.distortion_model", "radtan", "not supported"},
       "cam1"},
      {"kalibr ds alpha out of range",
       Replace(kb, "[-0.2, 0.58,", "[-0.2, 1.58,"),
       f,
       {"cam1.intrinsics", "alpha"},
       "cam1"},
      {"kalibr resolution",
       Replace(kb, "resolution: [1280, 1024]\n  rostopic: /mast",
               "resolution: [1280]\n  rostopic: /mast"),
       f,
       {"cam0.resolution", "expected 2 values"}},
      {"kalibr missing coeffs",
       Replace(kb, "distortion_coeffs: [0.021, -0.0048, 0.0011, -0.00021]",
               "distortion_coeffs: []"),
       f,
       {"cam0.distortion_coeffs", "expected 4 values (k1, k2, k3, k4)"}},
      {"ros unknown distortion",
       Replace(ros, "distortion_model: equidistant", "distortion_model: kannala"),
       f,
       {"distortion_model", "unknown distortion model 'kannala'"}},
      {"ros rational non-zero",
       Replace(
           Replace(
               Fixture("ros_camera_info_plumb_bob.yaml"),
               "cols: 5\n  data: [-0.294719, 0.08601, -0.0003341, -0.00054, -0.0105]",
               "cols: 8\n  data: [-0.294719, 0.08601, -0.0003341, -0.00054, -0.0105, 0.1, 0, 0]"),
           "plumb_bob", "rational_polynomial"),
       f,
       {"distortion_coefficients", "coefficient 6 is non-zero"}},
      {"basalt bad json",
       Replace(ba, "\"fx\": 300.5,", "\"fx\": 300.5,,"),
       "calib.json",
       {"not valid JSON"}},
      {"basalt missing fx",
       Replace(ba, "\"fx\": 300.5, ", ""),
       "calib.json",
       {"value0.intrinsics[0].intrinsics.fx", "missing key"}},
      {"basalt fov model",
       Replace(ba, "\"camera_type\": \"kb4\"", "\"camera_type\": \"fov\""),
       "calib.json",
       {"camera_type", "'fov' is not supported"}},
      {"basalt no value0", "{\"intrinsics\": []}", "calib.json", {"value0"}},
      // Found by fuzzing (tests/fuzz/regressions/camera/): both were internal errors.
      {"basalt number beyond a double",
       "{\"value0\": {\"T_imu_cam\": [1e400]}}",
       "calib.json",
       {"calib.json", "not valid JSON", "number overflow"}},
      {"kalibr resolution beyond an int",
       Replace(kb, "resolution: [1280, 1024]", "resolution: [1e68, 1024]"),
       f,
       {"cam0.resolution", "at most 1000000"}},
      {"basalt camera index", ba, "calib.json", {"no camera 7"}, "7"},
      {"ocam truncated",
       oc.substr(0, oc.find("#affine")),
       "calib_results.txt",
       {"file ends early", "affine c"}},
      {"ocam junk",
       Replace(oc, "1.000200", "1.0x0200"),
       "calib_results.txt",
       {"line 15", "'1.0x0200'"}},
      {"ocam positive a0",
       Replace(oc, "5 -3.000000e+02", "5 3.000000e+02"),
       "calib_results.txt",
       {"pol[0] must be negative"}},
      {"not yaml", "camera_matrix: [1, 2\n  : : :\n", f, {"not valid YAML"}},
      {"yaml scalar", "just a string\n", f, {"expected a YAML map"}},
      {"empty", "", f, {}},
      {"unknown format", "foo: 1\nbar: 2\n", f, {"cannot tell the calibration format"}},
      {"binary junk", std::string("\x01\x02\x7f\xff\xfe\x00\x10 :", 10), f, {}},
  };
}

INSTANTIATE_TEST_SUITE_P(CameraIo, BadCalibrationFile, ::testing::ValuesIn(Cases()),
                         [](const ::testing::TestParamInfo<BadFile>& i) {
                           std::string name = i.param.label;
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

TEST(ReadCamera, MissingFileIsAnIoError) {
  try {
    ReadCamera("/nonexistent/cam.yaml");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cam.yaml"), std::string::npos);
  }
}

TEST(ParseCameraFormat, UnknownNameIsAUsageError) {
  EXPECT_EQ(ParseCameraFormat("kalibr"), CameraFormat::kKalibr);
  EXPECT_THROW(ParseCameraFormat("matlab"), UsageError);
}

}  // namespace
}  // namespace optikin::io
