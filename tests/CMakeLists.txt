# Tests may depend on any module. One folder per module, plus integration, bench and fuzz.

if(HAPTICD_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)

  # Heap-allocation counting (replaces operator new in the binaries that link it).
  add_library(hapticd_test_support STATIC support/alloc_counter.cpp)
  add_library(hapticd::test_support ALIAS hapticd_test_support)
  target_include_directories(hapticd_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(hapticd_test_support PRIVATE hapticd_warnings)

  # How much longer "give it time" waits are under a sanitizer (support/time_scale.hpp).
  set(_hapticd_time_scale 1)
  if(HAPTICD_SANITIZE STREQUAL "thread")
    set(_hapticd_time_scale 5)
  elseif(HAPTICD_SANITIZE)
    set(_hapticd_time_scale 2)
  endif()

  # A network of a test's own (support/netns.hpp over tools/common's netns): two namespaces, a
  # veth pair, netem.
  add_library(hapticd_test_netns INTERFACE)
  add_library(hapticd::test_netns ALIAS hapticd_test_netns)
  target_include_directories(hapticd_test_netns INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(hapticd_test_netns INTERFACE hapticd::tools_common)

  # hapticd_add_test(NAME name SOURCES ... LIBS ... [LABELS label] [TIMEOUT seconds]
  #                  [INCLUDES dir...] [DEFINITIONS def...] [DEPENDS target...])
  # Builds one GoogleTest binary and registers each of its tests with ctest. INCLUDES adds private
  # include folders (e.g. daemon/src for a test of the daemon's internals), DEFINITIONS private
  # compile definitions, DEPENDS the targets (tools, plug-ins) the test runs, built before it.
  # Tests find shipped data through HAPTICD_CONFIG_DIR and built tools through HAPTICD_BIN_DIR.
  function(hapticd_add_test)
    cmake_parse_arguments(T "" "NAME;TIMEOUT;LABELS" "SOURCES;LIBS;INCLUDES;DEFINITIONS;DEPENDS"
      ${ARGN})
    if(T_UNPARSED_ARGUMENTS)
      message(FATAL_ERROR "hapticd_add_test(${T_NAME}): unexpected '${T_UNPARSED_ARGUMENTS}' "
        "(LABELS takes one label: unit, threads, dds, integration, soak or tool)")
    endif()
    if(NOT T_TIMEOUT)
      set(T_TIMEOUT 120)
    endif()
    # One label per test binary (CMake 3.25's gtest_discover_tests flattens a list of labels):
    # unit, threads, dds, integration, soak or tool.
    if(NOT T_LABELS)
      set(T_LABELS unit)
    endif()
    # Under TSan only the threaded and integration tests run (tools/check --sanitize): the others
    # are single-threaded and already run under ASan+UBSan, so they are neither built nor listed.
    set(_run ON)
    if(HAPTICD_SANITIZE STREQUAL "thread")
      set(_run OFF)
      if(T_LABELS MATCHES "^(threads|dds|integration|soak)$")
        set(_run ON)
      endif()
    endif()
    if(_run)
      add_executable(${T_NAME} ${T_SOURCES})
    else()
      add_executable(${T_NAME} EXCLUDE_FROM_ALL ${T_SOURCES})
    endif()
    # tools_common: support/daemon_process.hpp runs children through its spawner, and
    # support/test_domain.hpp claims DDS domains through its DomainClaim.
    target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main
      hapticd::tools_common Threads::Threads hapticd_warnings)
    target_include_directories(${T_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support ${T_INCLUDES})
    target_compile_definitions(${T_NAME} PRIVATE ${T_DEFINITIONS})
    if(T_DEPENDS)
      add_dependencies(${T_NAME} ${T_DEPENDS})
    endif()
    # nlohmann::json's checks on in every build type (support/json_checked.hpp says why).
    target_compile_options(${T_NAME} PRIVATE
      "$<$<COMPILE_LANGUAGE:CXX>:SHELL:-include ${PROJECT_SOURCE_DIR}/tests/support/json_checked.hpp>")
    if(HAPTICD_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # GCC 12 with -fsanitize at -O1 reports -Wmaybe-uninitialized inside libstdc++'s <regex>
      # (the std::function in _StateT), which several tests use: a known false positive of the
      # instrumentation, not of the tests. The product's code keeps the warning.
      target_compile_options(${T_NAME} PRIVATE -Wno-maybe-uninitialized)
    endif()
    target_compile_definitions(${T_NAME} PRIVATE
      HAPTICD_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
      HAPTICD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      HAPTICD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
      HAPTICD_TEST_TIME_SCALE=${_hapticd_time_scale})
    if(NOT _run)
      return()
    endif()
    gtest_discover_tests(${T_NAME}
      DISCOVERY_MODE PRE_TEST
      PROPERTIES
        TIMEOUT ${T_TIMEOUT}
        LABELS ${T_LABELS}
        ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/config/dds/cyclonedds-loopback.xml")
  endfunction()
endif()

# hapticd_add_subdirs(DIR...): each named folder below the calling one that has a CMakeLists.txt,
# in the order given (the module order, for the tests, the benchmarks and the fuzz targets).
function(hapticd_add_subdirs)
  foreach(dir ${ARGN})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
endfunction()

if(HAPTICD_BUILD_TESTS)
  hapticd_add_subdirs(common hand_model calibration drivers collision force_control daemon tools
    integration)
endif()

if(HAPTICD_BUILD_TESTS AND HAPTICD_BUILD_BENCHMARKS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
# The fuzz targets: libFuzzer executables in the fuzz preset, corpus-replay tests in the others
# (not under TSan: they are single-threaded, tests/fuzz/CMakeLists.txt).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt AND (HAPTICD_BUILD_FUZZERS OR
   (HAPTICD_BUILD_TESTS AND NOT HAPTICD_SANITIZE STREQUAL "thread")))
  add_subdirectory(fuzz)
endif()
