// Reading the calibration files users bring, in every supported format, and writing them back.
#include "optikin/io/camera_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core/persistence.hpp>

#include "optikin/core/error.h"

namespace optikin::io {
namespace {

using camera::Camera;

std::string Data(const std::string& name) {
  return std::string(OPTIKIN_TEST_DATA_DIR) + "/cameras/" + name;
}

std::string FileText(const std::string& path) {
  std::ifstream f(path);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

std::filesystem::path TempDir() {
  const auto dir =
      std::filesystem::temp_directory_path() / ("optikin_io_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

Camera Read(const std::string& name, const std::string& cam = "") {
  CameraReadOptions o;
  o.camera_name = cam;
  return ReadCamera(Data(name), o);
}

// Largest projection difference between two cameras over bearings seen by the first.
double MaxProjectionDifference(const Camera& a, const Camera& b) {
  EXPECT_EQ(a.width(), b.width());
  EXPECT_EQ(a.height(), b.height());
  double worst = 0;
  int n = 0;
  for (int v = 0; v < a.height(); v += 7) {
    for (int u = 0; u < a.width(); u += 7) {
      Vec3d ray;
      if (!a.Unproject(Vec2d(u, v), &ray)) continue;
      Vec2d pa, pb;
      EXPECT_TRUE(a.Project(ray, &pa));
      if (!b.Project(ray, &pb)) return INFINITY;
      worst = std::max(worst, (pa - pb).norm());
      ++n;
    }
  }
  EXPECT_GT(n, 1000);
  return worst;
}

std::vector<double> Params(const Camera& c) {
  std::vector<double> out;
  for (const auto& kv : camera::NamedParameters(c.model())) out.push_back(kv.second);
  return out;
}

TEST(ReadCamera, OpenCvFisheye) {
  CameraFormat f;
  const Camera c = ReadCamera(Data("opencv_fisheye.yaml"), {}, &f);
  EXPECT_EQ(f, CameraFormat::kOpenCv);
  EXPECT_EQ(c.model_name(), "kannala_brandt");
  EXPECT_EQ(c.width(), 1280);
  EXPECT_EQ(c.height(), 1024);
  EXPECT_EQ(Params(c),
            (std::vector<double>{300.5, 300.25, 641.2, 510.8, 0.021, -0.0048, 0.0011, -0.00021}));
}

TEST(ReadCamera, OpenCvLegacyCapitalisedKeys) {
  const Camera c = Read("opencv_pinhole_legacy.yaml");
  EXPECT_EQ(c.model_name(), "pinhole_radtan");
  EXPECT_EQ(c.width(), 752);
  EXPECT_EQ(Params(c), (std::vector<double>{461.6, 460.3, 362.7, 246.0, -0.294719, 0.08601,
                                            -0.0003341, -0.00054, -0.0105}));
}

TEST(ReadCamera, OpenCvOmnidirIsTheUnifiedModel) {
  const Camera c = Read("opencv_omnidir.yaml");
  EXPECT_EQ(c.model_name(), "unified");
  EXPECT_DOUBLE_EQ(Params(c)[4], 1.65);
}

TEST(ReadCamera, TheSameFisheyeInEveryFormatProjectsIdentically) {
  const Camera ref = Read("opencv_fisheye.yaml");
  for (const Camera& c :
       {Read("kalibr_camchain.yaml", "cam0"), Read("kalibr_camchain.yaml"),
        Read("ros_camera_info_equidistant.yaml"), Read("basalt_calibration.json")}) {
    EXPECT_EQ(c.model_name(), "kannala_brandt");
    EXPECT_LT(MaxProjectionDifference(ref, c), 1e-9);
  }
}

TEST(ReadCamera, KalibrAndBasaltParameterOrdersAgree) {
  // Kalibr ds [xi, alpha, fu, fv, pu, pv] vs Basalt {fx, fy, cx, cy, xi, alpha}.
  const Camera k_ds = Read("kalibr_camchain.yaml", "cam1");
  const Camera b_ds = Read("basalt_calibration.json", "1");
  EXPECT_EQ(k_ds.model_name(), "double_sphere");
  EXPECT_EQ(Params(k_ds), Params(b_ds));
  EXPECT_EQ(Params(Read("kalibr_camchain.yaml", "cam2")),
            Params(Read("basalt_calibration.json", "cam2")));
  EXPECT_EQ(Read("kalibr_camchain.yaml", "cam2").model_name(), "extended_unified");
}

TEST(ReadCamera, BasaltUcmAlphaIsKalibrOmniXi) {
  // Basalt ucm fx=300 alpha=0.6 is Mei/Kalibr omni with xi = 1.5 and fx = 750.
  const Camera basalt = Read("basalt_calibration.json", "3");
  const Camera kalibr = Read("kalibr_camchain.yaml", "cam4");
  EXPECT_EQ(basalt.model_name(), "unified");
  EXPECT_LT(MaxProjectionDifference(kalibr, basalt), 1e-9);
}

TEST(ReadCamera, KalibrOmniRadtanMatchesOpenCvOmnidir) {
  EXPECT_LT(
      MaxProjectionDifference(Read("opencv_omnidir.yaml"), Read("kalibr_camchain.yaml", "cam3")),
      1e-9);
}

TEST(ReadCamera, RosPlumbBobMatchesOpenCvPinhole) {
  const Camera ros = Read("ros_camera_info_plumb_bob.yaml");
  EXPECT_EQ(ros.name(), "narrow_stereo/left");
  EXPECT_LT(MaxProjectionDifference(Read("opencv_pinhole_legacy.yaml"), ros), 1e-9);
}

TEST(ReadCamera, KalibrCameraChoice) {
  EXPECT_EQ(Read("kalibr_camchain.yaml", "cam5").width(), 752);
  EXPECT_EQ(Read("kalibr_camchain.yaml", "cam5").name(), "cam5");
  try {
    Read("kalibr_camchain.yaml", "cam9");
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("kalibr_camchain.yaml"), std::string::npos) << m;
    EXPECT_NE(m.find("cam9"), std::string::npos) << m;
    EXPECT_NE(m.find("cam0, cam1, cam2, cam3, cam4, cam5"), std::string::npos) << m;
  }
}

// OCamCalib's own cam2world / world2cam (ocam_functions.cpp), in its frame: point2D = (row, col),
// x along rows, y along columns, z backwards.
struct OCamReference {
  std::vector<double> pol, invpol;
  double xc, yc, c, d, e;
  Vec3d Cam2World(double row, double col) const {
    const double invdet = 1 / (c - d * e);
    const double xp = invdet * ((row - xc) - d * (col - yc));
    const double yp = invdet * (-e * (row - xc) + c * (col - yc));
    const double r = std::sqrt(xp * xp + yp * yp);
    double zp = pol[0], r_i = 1;
    for (std::size_t i = 1; i < pol.size(); ++i) {
      r_i *= r;
      zp += r_i * pol[i];
    }
    return Vec3d(xp, yp, zp).normalized();
  }
  Vec2d World2Cam(const Vec3d& p) const {  // returns (row, col)
    const double norm = std::sqrt(p[0] * p[0] + p[1] * p[1]);
    const double theta = std::atan(p[2] / norm);
    double rho = invpol[0], t_i = 1;
    for (std::size_t i = 1; i < invpol.size(); ++i) {
      t_i *= theta;
      rho += t_i * invpol[i];
    }
    const double x = p[0] / norm * rho, y = p[1] / norm * rho;
    return Vec2d(x * c + y * d + xc, x * e + y + yc);
  }
};

TEST(ReadCamera, OCamCalibMatchesTheToolboxOwnFunctions) {
  const Camera cam = Read("ocamcalib_calib_results.txt");
  ASSERT_EQ(cam.model_name(), "scaramuzza");
  EXPECT_EQ(cam.width(), 1280);
  EXPECT_EQ(cam.height(), 1024);
  const auto& sp = std::get<camera::Scaramuzza>(cam.model()).params();
  const OCamReference ref{sp.pol, sp.invpol, 512.25, 640.75, 1.0002, 0.0003, -0.00015};
  ASSERT_EQ(ref.invpol.size(), 14u);
  for (int v = 0; v < cam.height(); v += 37) {
    for (int u = 0; u < cam.width(); u += 37) {
      Vec3d ours;
      if (!cam.Unproject(Vec2d(u, v), &ours)) continue;
      const Vec3d o = ref.Cam2World(v, u);    // OCamCalib: (row, col)
      const Vec3d theirs(o[1], o[0], -o[2]);  // -> optikin's x right, y down, z forward
      EXPECT_NEAR(ours.dot(theirs), 1.0, 1e-13) << u << "," << v;
      // world2cam uses the fitted inverse polynomial: equal to within its fit error.
      Vec2d uv;
      ASSERT_TRUE(cam.Project(ours, &uv));
      const Vec2d rc = ref.World2Cam(Vec3d(ours[1], ours[0], -ours[2]));
      EXPECT_LT((Vec2d(rc[1], rc[0]) - uv).norm(), 5e-3) << u << "," << v;
      EXPECT_LT((uv - Vec2d(u, v)).norm(), 1e-7);
    }
  }
}

TEST(DetectCameraFormat, FromNameAndContent) {
  auto detect = [](const std::string& n) {
    std::ifstream in(Data(n));
    std::stringstream ss;
    ss << in.rdbuf();
    return DetectCameraFormat(ss.str(), n);
  };
  EXPECT_EQ(detect("opencv_fisheye.yaml"), CameraFormat::kOpenCv);
  EXPECT_EQ(detect("opencv_pinhole_legacy.yaml"), CameraFormat::kOpenCv);
  EXPECT_EQ(detect("kalibr_camchain.yaml"), CameraFormat::kKalibr);
  EXPECT_EQ(detect("ros_camera_info_equidistant.yaml"), CameraFormat::kRos);
  EXPECT_EQ(detect("basalt_calibration.json"), CameraFormat::kBasalt);
  EXPECT_EQ(detect("ocamcalib_calib_results.txt"), CameraFormat::kOCamCalib);
}

struct WriteCase {
  std::string file, camera;
  CameraFormat format;
};

TEST(WriteCamera, EveryWritableModelReadsBackBitExact) {
  const std::vector<WriteCase> cases = {
      {"opencv_fisheye.yaml", "", CameraFormat::kOpenCv},
      {"opencv_fisheye.yaml", "", CameraFormat::kKalibr},
      {"opencv_fisheye.yaml", "", CameraFormat::kRos},
      {"opencv_pinhole_legacy.yaml", "", CameraFormat::kOpenCv},
      {"opencv_pinhole_legacy.yaml", "", CameraFormat::kRos},
      {"kalibr_camchain.yaml", "cam5", CameraFormat::kKalibr},
      {"opencv_omnidir.yaml", "", CameraFormat::kOpenCv},
      {"opencv_omnidir.yaml", "", CameraFormat::kKalibr},
      {"kalibr_camchain.yaml", "cam1", CameraFormat::kKalibr},
      {"kalibr_camchain.yaml", "cam2", CameraFormat::kKalibr},
  };
  const auto dir = TempDir();
  for (const WriteCase& wc : cases) {
    const Camera in = Read(wc.file, wc.camera);
    const std::string path =
        (dir / ("out_" + std::string(CameraFormatName(wc.format)) + ".yaml")).string();
    WriteCamera(in, path, wc.format);
    CameraFormat f;
    const Camera back = ReadCamera(path, {}, &f);
    EXPECT_EQ(f, wc.format) << wc.file;
    EXPECT_EQ(back.model_name(), in.model_name()) << wc.file;
    EXPECT_EQ(Params(back), Params(in)) << wc.file << " as " << CameraFormatName(wc.format);
    EXPECT_EQ(back.width(), in.width());
    EXPECT_EQ(back.height(), in.height());
    EXPECT_FALSE(std::filesystem::exists(path + ".tmp-optikin"));
  }
  std::filesystem::remove_all(dir);
}

TEST(WriteCamera, ModelsAFormatLacksAreRefusedClearly) {
  const Camera ds = Read("kalibr_camchain.yaml", "cam1");
  EXPECT_THROW(WriteCameraToString(ds, CameraFormat::kOpenCv), UnsupportedError);
  EXPECT_THROW(WriteCameraToString(ds, CameraFormat::kRos), UnsupportedError);
  const Camera ocam = Read("ocamcalib_calib_results.txt");
  try {
    WriteCameraToString(ocam, CameraFormat::kKalibr);
    FAIL();
  } catch (const UnsupportedError& e) {
    EXPECT_NE(std::string(e.what()).find("scaramuzza"), std::string::npos) << e.what();
  }
  // Kalibr's radtan has no k3.
  EXPECT_THROW(WriteCameraToString(Read("opencv_pinhole_legacy.yaml"), CameraFormat::kKalibr),
               UnsupportedError);
  EXPECT_THROW(WriteCameraToString(ds, CameraFormat::kBasalt), UnsupportedError);
}

TEST(WriteCamera, OpenCvFileStorageReadsWhatWeWrite) {
  const auto dir = TempDir();
  for (const char* name :
       {"opencv_fisheye.yaml", "opencv_omnidir.yaml", "opencv_pinhole_legacy.yaml"}) {
    const Camera c = Read(name);
    const std::string path = (dir / "for_opencv.yaml").string();
    WriteCamera(c, path, CameraFormat::kOpenCv);
    cv::FileStorage fs(path, cv::FileStorage::READ);
    ASSERT_TRUE(fs.isOpened()) << name;
    cv::Mat K, D;
    fs["camera_matrix"] >> K;
    fs["distortion_coefficients"] >> D;
    EXPECT_EQ(int(fs["image_width"]), c.width());
    EXPECT_EQ(int(fs["image_height"]), c.height());
    const auto p = Params(c);
    EXPECT_EQ(K.at<double>(0, 0), p[0]);
    EXPECT_EQ(K.at<double>(1, 1), p[1]);
    EXPECT_EQ(K.at<double>(0, 2), p[2]);
    EXPECT_EQ(K.at<double>(1, 2), p[3]);
    if (c.model_name() == "unified") {
      cv::Mat xi;
      fs["xi"] >> xi;
      EXPECT_EQ(xi.at<double>(0), p[4]);
      EXPECT_EQ(D.at<double>(0), p[5]);
    } else {
      EXPECT_EQ(D.at<double>(0), p[4]);
      EXPECT_EQ(D.at<double>(3), p[7]);
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(ReadCamera, ReadsWhatOpenCvFileStorageWrites) {
  const auto dir = TempDir();
  const std::string path = (dir / "written_by_opencv.yaml").string();
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "image_width" << 1280 << "image_height" << 1024;
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(310.1, 0, 640.3, 0, 309.9, 511.7, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat(cv::Vec4d(0.01, -0.002, 0.0003, -0.00004));
  }
  const Camera c = ReadCamera(path);
  EXPECT_EQ(c.model_name(), "kannala_brandt");
  EXPECT_EQ(Params(c),
            (std::vector<double>{310.1, 309.9, 640.3, 511.7, 0.01, -0.002, 0.0003, -0.00004}));
  std::filesystem::remove_all(dir);
}

// The optional `response` key: read in each YAML format (a camchain's per camera), absent means
// optikin's default, written back by every writer, and a bad value names the file and the key.
TEST(ReadCamera, TheResponseKeyInEveryYamlFormat) {
  const std::string opencv = FileText(Data("opencv_fisheye.yaml"));
  const std::string ros = FileText(Data("ros_camera_info_equidistant.yaml"));
  const std::string kalibr = FileText(Data("kalibr_camchain.yaml"));
  EXPECT_FALSE(ReadCameraFromString(opencv, "a.yaml").response().specified);
  const Camera o = ReadCameraFromString(opencv + "\nresponse: linear\n", "o.yaml");
  EXPECT_TRUE(o.response().specified);
  EXPECT_EQ(o.response().curve, camera::Response::Curve::kLinear);
  EXPECT_EQ(
      camera::ResponseName(ReadCameraFromString(ros + "\nresponse: srgb\n", "r.yaml").response()),
      "srgb");
  // A camchain: the response of the camera asked for, under its own key.
  std::string chain = kalibr;
  chain.replace(chain.find("cam1:"), 5, "cam1:\n  response: gamma 1.8");
  CameraReadOptions c1, c0;
  c1.camera_name = "cam1";
  c0.camera_name = "cam0";
  EXPECT_EQ(camera::ResponseName(ReadCameraFromString(chain, "k.yaml", c1).response()),
            "gamma 1.8");
  EXPECT_FALSE(ReadCameraFromString(chain, "k.yaml", c0).response().specified);
  // Written back by each writer that can hold the model.
  for (const CameraFormat f : {CameraFormat::kOpenCv, CameraFormat::kKalibr, CameraFormat::kRos}) {
    const Camera back = ReadCameraFromString(WriteCameraToString(o, f), "back.yaml");
    EXPECT_TRUE(back.response().specified) << CameraFormatName(f);
    EXPECT_EQ(back.response().curve, camera::Response::Curve::kLinear) << CameraFormatName(f);
    EXPECT_EQ(WriteCameraToString(ReadCameraFromString(opencv, "a.yaml"), f).find("response"),
              std::string::npos)
        << "no response line when the file had none, " << CameraFormatName(f);
  }
  try {
    ReadCameraFromString(opencv + "\nresponse: sepia\n", "bad.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.yaml"), std::string::npos) << m;
    EXPECT_NE(m.find("response"), std::string::npos) << m;
    EXPECT_NE(m.find("expected `linear`, `srgb` or `gamma G`"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace optikin::io
