# core: errors, small types. No third-party dependency but Eigen.
add_library(optikin_core STATIC core/error.cc)
target_include_directories(optikin_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                               $<INSTALL_INTERFACE:include>)
target_link_libraries(optikin_core PUBLIC Eigen3::Eigen)
optikin_target_defaults(optikin_core)

# camera: the camera models (header-only templates) and their non-template helpers.
# Ceres for ceres::Jet only; no OpenCV.
add_library(optikin_camera STATIC camera/camera.cc camera/response.cc camera/sphere.cc)
target_link_libraries(optikin_camera PUBLIC optikin_core Ceres::ceres)
optikin_target_defaults(optikin_camera)

# kinematics: the rover model as a kinematic tree and forward kinematics (templated for Jets).
add_library(optikin_kinematics STATIC kinematics/rover_model.cc kinematics/tag_family.cc)
target_link_libraries(optikin_kinematics PUBLIC optikin_core)
optikin_target_defaults(optikin_kinematics)

# estimate: the per-frame joint estimator (Ceres) and the poster's sequential method. No OpenCV.
add_library(optikin_estimate STATIC estimate/costs.cc estimate/joint_estimator.cc
                                    estimate/kinematics_jacobian.cc estimate/sequential_estimator.cc
                                    estimate/wheel_anchors.cc estimate/coarse_search.cc
                                    estimate/bounded_solve.cc estimate/wheel_consensus.cc
                                    estimate/joint_covariance.cc estimate/smoother.cc)
target_link_libraries(optikin_estimate PUBLIC optikin_camera optikin_kinematics Ceres::ceres)
optikin_target_defaults(optikin_estimate)

# io: reading and writing the calibration files users bring (OpenCV, Kalibr, ROS, Basalt,
# OCamCalib) and rover model files. Parsers are private dependencies.
# libdeflate: the inflate behind the fast PNG decoder (io/png.cc), 2.4x zlib's on camera frames.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET GLOBAL libdeflate)
# liburdfdom: the URDF import (io/urdf_import.cc), its parser a private dependency.
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET GLOBAL urdfdom)
add_library(optikin_io STATIC io/camera_io.cc io/camera_read_text.cc io/camera_read_yaml.cc
                              io/camera_write.cc io/log.cc io/measurements_io.cc io/png.cc
                              io/rover_io.cc io/states_io.cc io/text.cc io/urdf_import.cc
                              io/yaml_util.cc)
# (io reads and writes the estimators' and detectors' result types, from their headers only: it
# links neither, so the fuzz targets build without them.)
target_link_libraries(optikin_io PUBLIC optikin_camera optikin_kinematics
                                 PRIVATE yaml-cpp nlohmann_json::nlohmann_json ${OpenCV_LIBS}
                                         PkgConfig::LIBDEFLATE PkgConfig::URDFDOM)
optikin_target_defaults(optikin_io)

# bag: ROS bags read as logs (ROS 1 bags, MCAP and rosbag2's sqlite3 by our readers over zstd, lz4,
# bz2 and sqlite3; ROS 1 messages decoded with Debian's sensor_msgs; docs/log-format.md, "Bags").
find_package(RosMessages REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET GLOBAL libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET GLOBAL liblz4)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET GLOBAL sqlite3)
find_package(BZip2 REQUIRED)
add_library(optikin_bag STATIC bag/bag.cc bag/bag_log.cc bag/codecs.cc bag/mcap.cc bag/messages.cc
                               bag/ros1.cc bag/rosbag2_sqlite.cc bag/source.cc)
target_link_libraries(optikin_bag PUBLIC optikin_io
                                  PRIVATE RosMessages::RosMessages PkgConfig::ZSTD PkgConfig::LZ4
                                          PkgConfig::SQLITE3 BZip2::BZip2 PkgConfig::LIBDEFLATE yaml-cpp
                                          ${OpenCV_LIBS})
optikin_target_defaults(optikin_bag)

# sim: the synthetic world (renderer, trajectories). The tags' printed cells come from
# libapriltag through measure (measure/tag_cells.h).
add_library(optikin_sim STATIC sim/culling.cc sim/renderer.cc sim/scene.cc sim/sensor.cc
  sim/random_world.cc sim/shading.cc sim/synth.cc sim/terrain.cc sim/texture.cc sim/trajectory.cc)
target_link_libraries(optikin_sim PUBLIC optikin_camera optikin_kinematics optikin_io optikin_measure
                                  PRIVATE Threads::Threads)
optikin_target_defaults(optikin_sim)

# measure: the image layer (AprilTags, colour and correction markers, wheel flow) as bearings
# with covariance. OpenCV and libapriltag stay private.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc video)
add_library(optikin_measure STATIC
  measure/colour_markers.cc measure/components.cc measure/correction_markers.cc
  measure/apriltag_families.cc measure/good_features.cc measure/grid_map.cc measure/measurer.cc measure/model_points.cc
  measure/morphology.cc measure/occlusion.cc measure/response_estimate.cc
  measure/tag_edges.cc measure/tags.cc measure/tread.cc measure/wheel_flow.cc)
target_link_libraries(optikin_measure PUBLIC optikin_camera optikin_kinematics
                                      PRIVATE apriltag::apriltag apriltag::apriltag-utils
                                              ${OpenCV_LIBS})
optikin_target_defaults(optikin_measure)

# replay: running the estimators over a log and comparing them with the reference sensors.
add_library(optikin_replay STATIC replay/metrics.cc replay/pipeline.cc replay/runner.cc)
target_link_libraries(optikin_replay PUBLIC optikin_io optikin_measure optikin_estimate
                                     PRIVATE nlohmann_json::nlohmann_json)
optikin_target_defaults(optikin_replay)

# calibrate: the batch calibration solver (camera-to-mount pose, joint zero offsets). No OpenCV.
add_library(optikin_calibrate STATIC calibrate/calibrator.cc calibrate/observability.cc
                                     calibrate/reference.cc calibrate/report.cc calibrate/solver.cc)
target_link_libraries(optikin_calibrate PUBLIC optikin_estimate optikin_io optikin_measure
                                        Ceres::ceres Threads::Threads)
optikin_target_defaults(optikin_calibrate)

add_library(optikin INTERFACE)
target_link_libraries(optikin INTERFACE optikin_core optikin_camera optikin_kinematics optikin_io
                                          optikin_sim optikin_measure optikin_estimate
                                          optikin_replay optikin_calibrate optikin_bag)
add_library(optikin::optikin ALIAS optikin)
