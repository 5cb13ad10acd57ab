# core: errors, small types. No third-party dependency but Eigen.
add_library(optikin_core STATIC core/error.cc)
target_include_directories(optikin_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                               $<INSTALL_INTERFACE:include>)
target_link_libraries(optikin_core PUBLIC Eigen3::Eigen)
optikin_target_defaults(optikin_core)

# camera: the camera models (header-only templates) and their non-template helpers.
# Ceres for ceres::Jet only; no OpenCV.
add_library(optikin_camera STATIC camera/camera.cc camera/sphere.cc)
target_link_libraries(optikin_camera PUBLIC optikin_core Ceres::ceres)
optikin_target_defaults(optikin_camera)

# io: reading and writing the calibration files users bring (OpenCV, Kalibr, ROS, Basalt,
# OCamCalib). Parsers are private dependencies.
add_library(optikin_io STATIC io/camera_io.cc io/text.cc)
target_link_libraries(optikin_io PUBLIC optikin_camera PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
optikin_target_defaults(optikin_io)

add_library(optikin INTERFACE)
target_link_libraries(optikin INTERFACE optikin_core optikin_camera optikin_io)
add_library(optikin::optikin ALIAS optikin)
