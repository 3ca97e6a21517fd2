find_package(CLI11 REQUIRED)
add_executable(hapticd-calib-eval main.cpp)
target_link_libraries(hapticd-calib-eval PRIVATE hapticd::tools_common nlohmann_json::nlohmann_json hapticd::calib_sim CLI11::CLI11 hapticd_warnings)
# Built tree: the tool finds the shipped data beside its sources unless --config-dir says otherwise.
target_compile_definitions(hapticd-calib-eval PRIVATE HAPTICD_DEFAULT_CONFIG_DIR="${HAPTICD_DATA_DIR}")
