# `cmake --install` of the C++ library alone: the headers under <prefix>/include/napose and the
# CMake package napose (napose-config.cmake, its version file and the exported INTERFACE target
# napose::napose) under <prefix>/share/cmake/napose, so that a C++ project can
# find_package(napose) and link napose::napose. Included only outside scikit-build-core, so that
# none of it lands in the Python wheel.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(NAPOSE_INSTALL_CMAKEDIR "${CMAKE_INSTALL_DATADIR}/cmake/napose")

install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/napose"
        DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}"
        FILES_MATCHING PATTERN "*.hpp")
install(TARGETS napose EXPORT napose-targets)
install(EXPORT napose-targets
        NAMESPACE napose::
        FILE napose-targets.cmake
        DESTINATION "${NAPOSE_INSTALL_CMAKEDIR}")

configure_package_config_file(
  "${CMAKE_CURRENT_LIST_DIR}/napose-config.cmake.in"
  "${PROJECT_BINARY_DIR}/napose-config.cmake"
  INSTALL_DESTINATION "${NAPOSE_INSTALL_CMAKEDIR}")
# Header-only: any architecture; 0.x releases are compatible within a minor version.
write_basic_package_version_file(
  "${PROJECT_BINARY_DIR}/napose-config-version.cmake"
  COMPATIBILITY SameMinorVersion
  ARCH_INDEPENDENT)
install(FILES "${PROJECT_BINARY_DIR}/napose-config.cmake"
              "${PROJECT_BINARY_DIR}/napose-config-version.cmake"
        DESTINATION "${NAPOSE_INSTALL_CMAKEDIR}")
