// Reads a camera file through the installed optikin and round-trips a bearing.
#include <cstdio>

#include "optikin/camera/sphere.h"
#include "optikin/io/camera_io.h"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const optikin::camera::Camera cam = optikin::io::ReadCamera(argv[1]);
  const optikin::Vec3d ray = optikin::Vec3d(0.3, 0.2, -0.1).normalized();  // 96 deg off axis
  optikin::Vec2d uv;
  optikin::Vec3d back;
  if (!cam.Project(ray, &uv) || !cam.Unproject(uv, &back)) return 1;
  const double err = (back - ray).norm();
  std::printf("consumer: %s %dx%d, 96 deg ray -> (%.2f, %.2f) px, round trip %.1e\n",
              cam.model_name().c_str(), cam.width(), cam.height(), uv[0], uv[1], err);
  return err < 1e-12 ? 0 : 1;
}
