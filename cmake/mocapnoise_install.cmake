# `cmake --install build [--prefix P]`. Two components:
#   runtime      the binaries, the systemd unit, the example server configuration and hook, docs
#   development  mocapnoise_core (static), its public headers and the CMake package
#                (find_package(mocapnoise CONFIG) -> mocapnoise::core; tests/consumer uses it)
# Only mocapnoise_core is exported: it is the part a lab would embed. The server, the report
# library and the generated API code are not a public C++ interface.
include(CMakePackageConfigHelpers)
set(MOCAPNOISE_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/mocapnoise CACHE STRING
    "Where mocapnoiseConfig.cmake is installed (relative to the prefix)")
set(MOCAPNOISE_INSTALL_SYSTEMDDIR lib/systemd/system CACHE STRING
    "Where the mocapnoised.service unit is installed (relative to the prefix)")

# ---- development: the library, its headers, the package ----
install(TARGETS mocapnoise_core EXPORT mocapnoiseTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT development
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/include/mocapnoise
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT development FILES_MATCHING PATTERN "*.h")
install(FILES ${PROJECT_BINARY_DIR}/core/generated/mocapnoise/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/mocapnoise COMPONENT development)
install(EXPORT mocapnoiseTargets NAMESPACE mocapnoise:: DESTINATION ${MOCAPNOISE_INSTALL_CMAKEDIR}
        FILE mocapnoiseTargets.cmake COMPONENT development)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/mocapnoiseConfig.cmake.in
  ${PROJECT_BINARY_DIR}/mocapnoiseConfig.cmake INSTALL_DESTINATION ${MOCAPNOISE_INSTALL_CMAKEDIR})
# 0.x: a minor version may break the interface, so only the same minor version is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mocapnoiseConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mocapnoiseConfig.cmake
              ${PROJECT_BINARY_DIR}/mocapnoiseConfigVersion.cmake
        DESTINATION ${MOCAPNOISE_INSTALL_CMAKEDIR} COMPONENT development)

# ---- runtime: binaries (installed by server/ and client/), deploy files, docs ----
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/mocapnoised.json
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples COMPONENT runtime)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/deploy/hooks/post-trial.sh
        DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples COMPONENT runtime)
if(MOCAPNOISE_BUILD_SERVICE)
  # The unit names /usr/local/bin/mocapnoised (the default prefix); the installed copy names
  # the binary of the prefix actually installed into (`cmake --install --prefix` included).
  install(CODE "
    file(READ \"${PROJECT_SOURCE_DIR}/deploy/systemd/mocapnoised.service\" unit)
    set(bindir \"${CMAKE_INSTALL_BINDIR}\")
    if(NOT IS_ABSOLUTE \"\${bindir}\")
      set(bindir \"\${CMAKE_INSTALL_PREFIX}/\${bindir}\")
    endif()
    string(REPLACE \"/usr/local/bin/mocapnoised\" \"\${bindir}/mocapnoised\" unit \"\${unit}\")
    file(WRITE \"${PROJECT_BINARY_DIR}/install/mocapnoised.service\" \"\${unit}\")
  " COMPONENT runtime)
  install(FILES ${PROJECT_BINARY_DIR}/install/mocapnoised.service
          DESTINATION ${MOCAPNOISE_INSTALL_SYSTEMDDIR} COMPONENT runtime)
endif()
