# libFuzzer harnesses (issue 22), a project of their own: scripts/fuzz.sh configures it with
# clang and -fsanitize=fuzzer,address,undefined. Each harness compiles only the library sources
# its parser needs (instrumented); OpenVDB, lcms2 and the other system libraries are linked as
# Debian ships them (not instrumented: OSS-Fuzz fuzzes those).
cmake_minimum_required(VERSION 3.18)
project(metamer_fuzz CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(CMAKE_MODULE_PATH "/usr/lib/x86_64-linux-gnu/cmake/OpenVDB" ${CMAKE_MODULE_PATH})
find_package(OpenVDB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCMS2 REQUIRED IMPORTED_TARGET lcms2)
find_package(nlohmann_json REQUIRED)
find_package(glm REQUIRED)

set(flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1
          -D_GLIBCXX_ASSERTIONS)
file(STRINGS ${root}/CMakeLists.txt version_line REGEX "^project\\(Metamer VERSION")
string(REGEX MATCH "VERSION ([0-9.]+)" _ "${version_line}")
set(PROJECT_VERSION ${CMAKE_MATCH_1})
configure_file(${root}/pipeline/core/Version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/metamer/core/Version.h @ONLY)

function(metamer_fuzzer name)
    cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${F_SOURCES})
    target_include_directories(${name} PRIVATE ${root}/pipeline/include
                               ${CMAKE_CURRENT_BINARY_DIR}/include)
    target_compile_options(${name} PRIVATE ${flags})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE ${F_LIBS})
endfunction()

metamer_fuzzer(fuzz_vdb
    SOURCES FuzzVdb.cc ${root}/pipeline/io/VdbFile.cc ${root}/pipeline/io/SurfaceVolume.cc
            ${root}/pipeline/core/Error.cc ${root}/pipeline/core/AtomicOutput.cc
    LIBS OpenVDB::openvdb nlohmann_json::nlohmann_json glm::glm)
metamer_fuzzer(fuzz_cgats
    SOURCES FuzzCgats.cc ${root}/pipeline/io/Cgats.cc ${root}/pipeline/core/Error.cc
            ${root}/pipeline/core/AtomicOutput.cc
    LIBS PkgConfig::LCMS2)
