cmake_minimum_required(VERSION 3.25)
project(hapticd VERSION 0.1.0 LANGUAGES C CXX
  DESCRIPTION "Real-time haptic runtime daemon for CyberGlove / CyberGrasp / CyberForce")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(HAPTICD_WERROR "Treat compiler warnings as errors (CI)" OFF)
option(HAPTICD_BUILD_TESTS "Build the test suite" ON)
option(HAPTICD_BUILD_BENCHMARKS "Build the benchmarks in tests/bench" ON)
option(HAPTICD_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
# The shipped data the tools read by default (profiles, poses, constraints): this tree's config/,
# or where the package installs it (tools/package sets /usr/share/hapticd).
set(HAPTICD_DATA_DIR "${PROJECT_SOURCE_DIR}/config" CACHE PATH "Default data folder of the tools")
set(HAPTICD_SANITIZE "" CACHE STRING "Sanitizers to build with: empty, 'address;undefined' or 'thread'")

# ---- warnings and sanitizers, for our own targets only ---------------------------------------
add_library(hapticd_warnings INTERFACE)
target_compile_options(hapticd_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
    -Woverloaded-virtual -Wcast-align -Wformat=2 -Wimplicit-fallthrough>
  $<$<BOOL:${HAPTICD_WERROR}>:-Werror>)

if(HAPTICD_SANITIZE)
  string(REPLACE ";" "," _san "${HAPTICD_SANITIZE}")
  add_compile_options(-fsanitize=${_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${_san})
endif()

if(HAPTICD_BUILD_FUZZERS)
  # Coverage instrumentation for the code the fuzzers link (not just the fuzzer's own file), so
  # libFuzzer is guided by the parsers it exercises; executables get the sanitizer runtimes.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies: Debian packages only --------------------------------------------------------
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)  # JSON: the status reply, the tools' --json, tests

# ---- one library per module, in dependency order ----------------------------------------------
# A module may depend only on modules before it in this list; hapticd_add_module enforces it.
set(HAPTICD_MODULE_ORDER common hand_model calibration drivers drivers_sim collision force_control daemon)

# hapticd_add_module(NAME name SOURCES ... [DEPS hapticd::x ...] [LIBS other ...])
function(hapticd_add_module)
  cmake_parse_arguments(M "" "NAME" "SOURCES;DEPS;LIBS" ${ARGN})
  list(FIND HAPTICD_MODULE_ORDER ${M_NAME} _self)
  if(_self EQUAL -1)
    message(FATAL_ERROR "module ${M_NAME} is not in HAPTICD_MODULE_ORDER")
  endif()
  foreach(dep IN LISTS M_DEPS)
    string(REPLACE "hapticd::" "" _dep_name ${dep})
    list(FIND HAPTICD_MODULE_ORDER ${_dep_name} _dep)
    if(_dep EQUAL -1 OR NOT _dep LESS _self)
      message(FATAL_ERROR "module ${M_NAME} may not depend on ${dep}: the order is ${HAPTICD_MODULE_ORDER}")
    endif()
  endforeach()
  add_library(hapticd_${M_NAME} STATIC ${M_SOURCES})
  add_library(hapticd::${M_NAME} ALIAS hapticd_${M_NAME})
  target_include_directories(hapticd_${M_NAME}
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(hapticd_${M_NAME} PUBLIC ${M_DEPS} ${M_LIBS} PRIVATE hapticd_warnings)
endfunction()

add_subdirectory(common)
add_subdirectory(hand_model)
add_subdirectory(calibration)
add_subdirectory(drivers)
add_subdirectory(collision)
add_subdirectory(force_control)
add_subdirectory(daemon)
add_subdirectory(tools)
add_subdirectory(config)

# ---- install and the Debian package (tools/package, docs/DEPLOY.md) ----------------------------
# The daemon, its mesh importer beside it (default_mesh_importer() looks next to the running
# executable) and the tools a workstation's operator uses; config/CMakeLists.txt installs the data,
# the configuration and the system integration.
set(HAPTICD_INSTALLED_PROGRAMS hapticd hapticd-mesh-import hapticd-calibrate hapticd-ctl
  hapticd-echo hapticd-glove-probe hapticd-glove-sim hapticd-hand hapticd-touch hapticd-record
  hapticd-replay hapticd-keystore hapticd-force-bridge)
foreach(p IN LISTS HAPTICD_INSTALLED_PROGRAMS)
  if(TARGET ${p})
    install(TARGETS ${p} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endforeach()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME hapticd)
set(CPACK_PACKAGE_CONTACT "hapticd maintainers <hapticd@example.org>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time haptic runtime daemon for CyberGlove, CyberGrasp and CyberForce")
set(CPACK_PACKAGE_DESCRIPTION "hapticd drives a CyberGlove, a CyberGrasp and a CyberForce at 1 kHz so
that blind people can explore 3D models by touch: per-user glove calibration,
an anatomically constrained hand, contacts and forces, DDS output.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE https://github.com/hapticd/hapticd)
# Shared-library dependencies computed by dpkg-shlibdeps; by hand only what is not a library:
# systemd (the unit, systemd-sysusers in postinst).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${HAPTICD_DEB_CONTROL_EXTRA})
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
include(CPack)

# Under ASan+UBSan, the sources that include CLI11 are compiled at -O0. CLI11 2.1 is header-only,
# so its whole parser is compiled again in each of them: at -O1 with UBSan that was 361 of the
# build's 1674 compile-seconds (17 files), three times their cost at -O0. What they run (argument
# parsing, then calls into the libraries) is no heavier at -O0, and the sanitizers check it alike.
if(HAPTICD_SANITIZE MATCHES "address")
  file(GLOB _hapticd_cli_dirs LIST_DIRECTORIES true ${PROJECT_SOURCE_DIR}/tools/*)
  list(APPEND _hapticd_cli_dirs ${PROJECT_SOURCE_DIR}/daemon)
  foreach(dir IN LISTS _hapticd_cli_dirs)
    if(NOT EXISTS ${dir}/CMakeLists.txt)
      continue()
    endif()
    file(GLOB _srcs ${dir}/*.cpp ${dir}/src/*.cpp)
    foreach(src IN LISTS _srcs)
      file(STRINGS ${src} _uses_cli REGEX "^#include <CLI/CLI\\.hpp>")
      if(_uses_cli)
        set_source_files_properties(${src} DIRECTORY ${dir} PROPERTIES COMPILE_OPTIONS -O0)
      endif()
    endforeach()
  endforeach()
endif()

if(HAPTICD_BUILD_TESTS OR HAPTICD_BUILD_FUZZERS)
  enable_testing()
  add_subdirectory(tests)
endif()
