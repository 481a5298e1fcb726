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

# libFuzzer harnesses (tests/fuzz): scripts/fuzz.sh --ci builds them with clang (ASan + UBSan),
# replays the kept regressions and runs each a few seconds on its corpus (77 = no clang).
add_test(NAME fuzz.short COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh --ci)
set_tests_properties(fuzz.short PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
                     ENVIRONMENT "FUZZ_BUILD=${CMAKE_BINARY_DIR}/fuzz")
