# hapticd-view: the live viewer. A DDS subscriber that serves one page (web/) and streams to it over
# a WebSocket (websocketpp with standalone asio: Debian libwebsocketpp-dev, libasio-dev).
find_package(CLI11 REQUIRED)
find_package(websocketpp REQUIRED CONFIG)
find_path(HAPTICD_ASIO_INCLUDE asio.hpp REQUIRED)

# websocketpp 0.8.2 does not compile as C++20 (template-ids on its constructors and
# destructors): its one translation unit is C++17, behind a header that names none of its types.
add_library(hapticd_view_web STATIC web_server.cpp)
set_target_properties(hapticd_view_web PROPERTIES CXX_STANDARD 17)
target_compile_definitions(hapticd_view_web PRIVATE ASIO_STANDALONE)
target_include_directories(hapticd_view_web SYSTEM PRIVATE ${HAPTICD_ASIO_INCLUDE})
target_link_libraries(hapticd_view_web PRIVATE websocketpp::websocketpp Threads::Threads
  hapticd_warnings)
# asio's atomic_thread_fence is not modelled by ThreadSanitizer; GCC warns on each (-Wtsan), which
# -Werror would make an error in a file whose only fences are asio's. TSan still instruments it.
if("thread" IN_LIST HAPTICD_SANITIZE)
  target_compile_options(hapticd_view_web PRIVATE -Wno-tsan)
endif()

add_executable(hapticd-view main.cpp)
target_link_libraries(hapticd-view PRIVATE hapticd_view_web hapticd::tools_common hapticd::drivers
  hapticd::daemon_dds nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads hapticd_warnings)
# Where the default device profiles (force arrow scale) are looked for: this tree, then the package.
include(GNUInstallDirs)
target_compile_definitions(hapticd-view PRIVATE
  HAPTICD_VIEW_SOURCE_CONFIG="${PROJECT_SOURCE_DIR}/config"
  HAPTICD_VIEW_INSTALLED_CONFIG="${CMAKE_INSTALL_FULL_DATADIR}/hapticd")

# The page and three.js, copied where hapticd-view looks for them (bin/../share/hapticd-view).
# three.js comes from npm through web/package-lock.json: tools/setup-deps runs `npm ci` in web/;
# the build never downloads it.
set(_web ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(_three ${_web}/node_modules/three/build)
set(_out ${CMAKE_BINARY_DIR}/share/hapticd-view)
if(NOT EXISTS ${_three}/three.module.js)
  message(WARNING "hapticd-view: ${_three}/three.module.js is missing: run tools/setup-deps "
    "(npm ci in tools/hapticd-view/web) before building hapticd-view")
endif()
add_custom_command(
  OUTPUT ${_out}/index.html ${_out}/viewer.js ${_out}/three/three.module.js ${_out}/three/three.core.js
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_out}/three
  COMMAND ${CMAKE_COMMAND} -E copy ${_web}/index.html ${_web}/viewer.js ${_out}/
  COMMAND ${CMAKE_COMMAND} -E copy ${_three}/three.module.js ${_three}/three.core.js ${_out}/three/
  DEPENDS ${_web}/index.html ${_web}/viewer.js ${_three}/three.module.js ${_three}/three.core.js
  COMMENT "hapticd-view: the page and three.js into share/hapticd-view"
  VERBATIM)
add_custom_target(hapticd-view-page ALL
  DEPENDS ${_out}/index.html ${_out}/viewer.js ${_out}/three/three.module.js)
add_dependencies(hapticd-view hapticd-view-page)
