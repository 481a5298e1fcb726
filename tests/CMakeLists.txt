find_package(GTest CONFIG REQUIRED)
include(GoogleTest)
# One test binary; test files mirror pipeline/ (tests/<stage>/TestX.cc) plus CLI tests.
file(GLOB_RECURSE test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/Test*.cc)
add_executable(metamer_tests ${test_sources})
target_link_libraries(metamer_tests PRIVATE metamer::pipeline metamer::plugins GTest::gtest_main
                      OpenMeshCore PkgConfig::OIIO PkgConfig::LCMS2 PkgConfig::LIBZIP nlohmann_json::nlohmann_json metamer_warnings)
target_compile_definitions(metamer_tests PRIVATE
    METAMER_BINARY="$<TARGET_FILE:metamer>"
    METAMER_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    METAMER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(metamer_tests metamer)
gtest_discover_tests(metamer_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# The scheduler flows of docs/shards.md, as real runs (exit 77 = skipped: no root, no Slurm,
# no GNU parallel). They start daemons, so they run one at a time.
foreach(flow slurm_array parallel_hosts)
    add_test(NAME scheduler.${flow}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scheduler/${flow}.sh $<TARGET_FILE:metamer>
                     ${PROJECT_SOURCE_DIR}/scenes/default/scene.json 4)
    set_tests_properties(scheduler.${flow} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 400
                         RUN_SERIAL TRUE)
endforeach()

# The installed tree (docs/install.md): cmake --install into a prefix under the build folder, the
# installed command run from there, tests/install/consumer built against it through
# find_package(Metamer) and through pkg-config, and run.
add_test(NAME install.consumer
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/run.sh ${CMAKE_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(install.consumer PROPERTIES TIMEOUT 300)

# The sanitizer build (scripts/sanitize.sh): build-asan, a clang build of the library, the
# metamer command and the libFuzzer harnesses with AddressSanitizer, UndefinedBehaviorSanitizer
# and _GLIBCXX_ASSERTIONS. One CTest fixture builds it (exit 77 = no clang: every test below is
# skipped); sanitize.cli runs a reduced CLI test set, one test or more per tool, on that
# command; fuzz.short.NAME replays each harness's regressions and runs it from a fixed seed for
# a fixed number of inputs (deterministic).
option(METAMER_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only)" OFF)
if(METAMER_FUZZ)
    add_subdirectory(fuzz)
endif()
set(sanitize_env "SANITIZE_BUILD=${CMAKE_BINARY_DIR}/asan")
add_test(NAME sanitize.build COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh --build)
# COST: CTest starts the longest test first, so the build overlaps the other tests.
set_tests_properties(sanitize.build PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1500 COST 10000
                     FIXTURES_SETUP asan ENVIRONMENT "${sanitize_env}")
add_test(NAME sanitize.cli
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/sanitize.sh --tests $<TARGET_FILE:metamer_tests>)
set_tests_properties(sanitize.cli PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
                     FIXTURES_REQUIRED asan ENVIRONMENT "${sanitize_env}")
foreach(harness vdb cgats obj ply off stl gltf wrl 3mf scene printer icc stack)
    add_test(NAME fuzz.short.${harness}
             COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh --ci ${harness})
    set_tests_properties(fuzz.short.${harness} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
                         FIXTURES_REQUIRED asan ENVIRONMENT "${sanitize_env}")
endforeach()

# Formatting (.clang-format): every tracked C++ source as clang-format 14 writes it (77 = no
# clang-format).
add_test(NAME format.check COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check-format.sh)
set_tests_properties(format.check PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
