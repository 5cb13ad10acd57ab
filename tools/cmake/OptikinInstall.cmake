# Installs the libraries and headers and exports the CMake package:
#   find_package(optikin) -> optikin::optikin
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(OPTIKIN_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/optikin)

install(TARGETS optikin_core optikin_camera optikin_kinematics optikin_io optikin_sim optikin_measure optikin_estimate optikin_replay optikin_calibrate optikin_bag optikin
        EXPORT optikinTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/optikin DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS optikin_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/plot_replay.py DESTINATION ${CMAKE_INSTALL_DATADIR}/optikin)
install(EXPORT optikinTargets NAMESPACE optikin:: DESTINATION ${OPTIKIN_CMAKE_DIR})

configure_package_config_file(${PROJECT_SOURCE_DIR}/tools/cmake/optikinConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/optikinConfig.cmake
                              INSTALL_DESTINATION ${OPTIKIN_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/optikinConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/optikinConfig.cmake
              ${PROJECT_BINARY_DIR}/optikinConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/tools/cmake/FindRosMessages.cmake
        DESTINATION ${OPTIKIN_CMAKE_DIR})
