# hapticd-keystore: the DDS Security keystore (SROS2 layout, EC P-256, signed governance and
# role-derived permissions) made through OpenSSL's libcrypto (Debian: libssl-dev).
find_package(CLI11 REQUIRED)
find_package(OpenSSL REQUIRED)
add_library(hapticd_keystore STATIC keystore.cpp)
target_include_directories(hapticd_keystore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hapticd_keystore PRIVATE OpenSSL::Crypto hapticd::common hapticd_warnings)
add_executable(hapticd-keystore main.cpp)
target_link_libraries(hapticd-keystore PRIVATE hapticd_keystore hapticd::tools_common CLI11::CLI11
  hapticd_warnings)
