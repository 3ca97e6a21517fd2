find_package(CLI11 REQUIRED)
add_executable(hapticd-hand main.cpp)
target_link_libraries(hapticd-hand PRIVATE hapticd::tools_common hapticd::hand_model CLI11::CLI11 hapticd_warnings)
# Default constraint file: the source tree's config/ (override with --constraints).
target_compile_definitions(hapticd-hand PRIVATE
  HAPTICD_DEFAULT_CONSTRAINTS="${HAPTICD_DATA_DIR}/hand/constraints.ini")
