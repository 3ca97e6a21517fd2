# Fuzz targets for every parser of outside input, built one of two ways:
# - fuzz preset (clang, HAPTICD_BUILD_FUZZERS): libFuzzer executables; tools/fuzz TARGET SECONDS
#   runs one on its corpus in tests/fuzz/corpus/TARGET/, tools/check --sanitize each briefly.
# - every other build with tests: the same target linked with replay_main.cpp, and a ctest
#   TARGET_corpus that feeds it each committed input once (under ASan+UBSan in that preset), so
#   plain tools/check runs every target on its seed corpus and a crash input added to the corpus
#   stays a regression test.

# hapticd_add_fuzzer(NAME name SOURCES ... LIBS ...)
function(hapticd_add_fuzzer)
  cmake_parse_arguments(F "" "NAME" "SOURCES;LIBS" ${ARGN})
  if(HAPTICD_BUILD_FUZZERS)
    add_executable(${F_NAME} ${F_SOURCES})
    target_compile_options(${F_NAME} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${F_NAME} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    add_executable(${F_NAME} ${F_SOURCES} ${HAPTICD_FUZZ_DIR}/replay_main.cpp)
    target_link_libraries(${F_NAME} PRIVATE hapticd_warnings)
    add_test(NAME ${F_NAME}_corpus COMMAND ${F_NAME} ${HAPTICD_FUZZ_DIR}/corpus/${F_NAME})
    set_tests_properties(${F_NAME}_corpus PROPERTIES LABELS unit TIMEOUT 60)
  endif()
  target_link_libraries(${F_NAME} PRIVATE ${F_LIBS})
  # Shipped data a target needs besides its input (the glove profile of the calibration imports).
  target_compile_definitions(${F_NAME} PRIVATE HAPTICD_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endfunction()
set(HAPTICD_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})

foreach(dir hand_model calibration drivers collision force_control daemon)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
