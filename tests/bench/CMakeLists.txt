# Google Benchmarks: one folder per module. Never run by ctest as timed tests; tools/bench runs them.
find_package(benchmark REQUIRED)

# hapticd_add_bench(NAME name SOURCES ... LIBS ... [INCLUDES dir...] [DEPENDS target...])
function(hapticd_add_bench)
  cmake_parse_arguments(B "" "NAME" "SOURCES;LIBS;INCLUDES;DEPENDS" ${ARGN})
  add_executable(${B_NAME} ${B_SOURCES})
  target_include_directories(${B_NAME} PRIVATE ${B_INCLUDES})
  if(B_DEPENDS)
    add_dependencies(${B_NAME} ${B_DEPENDS})
  endif()
  target_link_libraries(${B_NAME} PRIVATE ${B_LIBS} benchmark::benchmark Threads::Threads
    hapticd_warnings)
  target_compile_definitions(${B_NAME} PRIVATE
    HAPTICD_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
    HAPTICD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
endfunction()

hapticd_add_subdirs(hand_model calibration drivers collision force_control daemon)
