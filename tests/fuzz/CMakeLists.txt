# libFuzzer harnesses (issue 22). Built only in the sanitizer build (scripts/sanitize.sh
# configures build-asan with clang, -fsanitize=address,undefined,fuzzer-no-link and
# -DMETAMER_FUZZ=ON), so the whole library they call is instrumented once and shared with the
# sanitizer test run. OpenVDB, OpenMesh, OpenImageIO, lcms2 and the other system libraries are
# linked as Debian ships them, not instrumented (OSS-Fuzz fuzzes most of them).
function(metamer_fuzzer name)
    add_executable(fuzz_${name} ${ARGN})
    target_link_libraries(fuzz_${name} PRIVATE metamer::pipeline metamer::plugins
                          OpenMeshCore PkgConfig::OIIO PkgConfig::LCMS2 nlohmann_json::nlohmann_json)
    target_compile_definitions(fuzz_${name} PRIVATE
        METAMER_FUZZ_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(metamer_fuzzers fuzz_${name})
endfunction()

add_custom_target(metamer_fuzzers)
metamer_fuzzer(vdb FuzzVdb.cc)
metamer_fuzzer(cgats FuzzCgats.cc)
# One harness source for the mesh formats, told its extension.
foreach(format obj ply off stl wrl 3mf)
    metamer_fuzzer(${format} FuzzMesh.cc)
    target_compile_definitions(fuzz_${format} PRIVATE METAMER_FUZZ_EXTENSION=".${format}")
endforeach()
metamer_fuzzer(gltf FuzzMesh.cc)
target_compile_definitions(fuzz_gltf PRIVATE METAMER_FUZZ_EXTENSION=".gltf")
metamer_fuzzer(scene FuzzScene.cc)
metamer_fuzzer(printer FuzzPrinter.cc)
metamer_fuzzer(icc FuzzIcc.cc)
metamer_fuzzer(stack FuzzStack.cc)
