find_package(CLI11 REQUIRED)
# Glove captures (record and replay), shared by the probe and tests/drivers/captures.
add_library(hapticd_glove_capture STATIC glove_capture.cpp)
add_library(hapticd::glove_capture ALIAS hapticd_glove_capture)
target_include_directories(hapticd_glove_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hapticd_glove_capture PUBLIC hapticd::drivers PRIVATE hapticd_warnings)
add_executable(hapticd-glove-probe main.cpp)
target_link_libraries(hapticd-glove-probe PRIVATE hapticd::tools_common nlohmann_json::nlohmann_json hapticd::drivers_sim hapticd::drivers hapticd::glove_capture CLI11::CLI11
  hapticd_warnings)
