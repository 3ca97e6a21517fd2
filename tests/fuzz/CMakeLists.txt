# Fuzz targets for every parser of outside input, built one of two ways:
# - fuzz preset (clang, HAPTICD_BUILD_FUZZERS): libFuzzer executables; tools/fuzz TARGET SECONDS
#   runs one on its corpus in tests/fuzz/corpus/TARGET/, tools/check --fuzz each briefly.
# - every other build with tests: the same target linked with replay_main.cpp, and a ctest
#   TARGET_corpus that feeds it each committed input once and then MUTATIONS inputs mutated from
#   them by a seeded mutator (the same ones every run; at most 10 s), under ASan+UBSan in that
#   preset. So plain tools/check puts every parser through its seed corpus and thousands of
#   damaged inputs, and a crash input added to the corpus stays a regression test.

# hapticd_add_fuzzer(NAME name SOURCES ... LIBS ... [MUTATIONS n])  (n defaults to 10000)
function(hapticd_add_fuzzer)
  cmake_parse_arguments(F "" "NAME;MUTATIONS" "SOURCES;LIBS" ${ARGN})
  if(NOT DEFINED F_MUTATIONS)
    set(F_MUTATIONS 10000)
  endif()
  if(HAPTICD_BUILD_FUZZERS)
    add_executable(${F_NAME} ${F_SOURCES})
    target_compile_options(${F_NAME} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${F_NAME} PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    add_executable(${F_NAME} ${F_SOURCES} ${HAPTICD_FUZZ_DIR}/replay_main.cpp)
    target_link_libraries(${F_NAME} PRIVATE hapticd_warnings)
    add_test(NAME ${F_NAME}_corpus COMMAND ${F_NAME} --mutations ${F_MUTATIONS} --max-seconds 10
      ${HAPTICD_FUZZ_DIR}/corpus/${F_NAME})
    set_tests_properties(${F_NAME}_corpus PROPERTIES LABELS unit TIMEOUT 60)
  endif()
  target_link_libraries(${F_NAME} PRIVATE ${F_LIBS})
  target_include_directories(${F_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  # Shipped data a target needs besides its input (the glove profile of the calibration imports).
  target_compile_definitions(${F_NAME} PRIVATE HAPTICD_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
endfunction()
set(HAPTICD_FUZZ_DIR ${CMAKE_CURRENT_SOURCE_DIR})

# The replay harness finds a planted bug the seed does not trigger, and says how to reproduce it
# (its corpus is not under corpus/, which holds one folder per libFuzzer target).
if(NOT HAPTICD_BUILD_FUZZERS)
  add_executable(fuzz_replay_selftest replay_selftest.cpp replay_main.cpp)
  target_link_libraries(fuzz_replay_selftest PRIVATE hapticd_warnings)
  # (Through sh: the planted abort() must not fail the test, only the missing report.)
  add_test(NAME fuzz_replay_selftest COMMAND sh -c "\"$0\" --mutations 3000 \"$1\" 2>&1; true"
    $<TARGET_FILE:fuzz_replay_selftest> ${CMAKE_CURRENT_SOURCE_DIR}/corpus_selftest)
  set_tests_properties(fuzz_replay_selftest PROPERTIES LABELS unit TIMEOUT 60
    PASS_REGULAR_EXPRESSION "the target crashed on mutation [0-9]+ of seed 1: .* --seed 1 --save-input [0-9]+ FILE")
endif()

hapticd_add_subdirs(hand_model calibration drivers collision force_control daemon)
