# The parser's source is compiled into the fuzzer so that libFuzzer's coverage instrumentation
# sees it (the hapticd_collision library itself is built without -fsanitize=fuzzer).
hapticd_add_fuzzer(NAME fuzz_scene_parser
  SOURCES fuzz_scene_parser.cpp ${PROJECT_SOURCE_DIR}/collision/src/scene_parser.cpp
    ${PROJECT_SOURCE_DIR}/common/src/ini.cpp ${PROJECT_SOURCE_DIR}/common/src/text.cpp
  LIBS Eigen3::Eigen)
target_include_directories(fuzz_scene_parser PRIVATE ${PROJECT_SOURCE_DIR}/collision/include
  ${PROJECT_SOURCE_DIR}/common/include)

# Mesh files (OBJ, STL, glTF, GLB) through assimp and load_mesh's checks. Few mutations in the
# ctest: assimp's importer set-up makes each run slow (about 9 a second under ASan).
hapticd_add_fuzzer(NAME fuzz_mesh_loader
  SOURCES fuzz_mesh_loader.cpp
  LIBS hapticd::collision
  MUTATIONS 300)
if(NOT HAPTICD_BUILD_FUZZERS)
  # assimp's own leaks on malformed files (tests/lsan.supp says which), as in tools/fuzz.
  set_tests_properties(fuzz_mesh_loader_corpus PROPERTIES
    ENVIRONMENT "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/lsan.supp")
endif()
