# Command-line tools. Each tool is one folder with its own CMakeLists.txt; tools may use any module.
# Under TSan only the threaded, DDS and integration tests are built (tests/CMakeLists.txt), so a
# tool is built only when one of them depends on it (add_dependencies), not for its own sake.
add_subdirectory(common)

set(_hapticd_tools_excluded "")
if(HAPTICD_SANITIZE STREQUAL "thread")
  set(_hapticd_tools_excluded EXCLUDE_FROM_ALL)
endif()
foreach(tool calib-sim hapticd-hand hapticd-glove-sim hapticd-glove-probe hapticd-calibrate hapticd-calib-eval
             hapticd-touch hapticd-echo hapticd-ctl hapticd-soak hapticd-record hapticd-replay hapticd-explore hapticd-keystore make-demo-scene
             hapticd-view hapticd-force-bridge)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${tool}/CMakeLists.txt)
    add_subdirectory(${tool} ${_hapticd_tools_excluded})
  endif()
endforeach()
