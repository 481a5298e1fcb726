cmake_minimum_required(VERSION 3.18)
project(Metamer VERSION 0.1.0 LANGUAGES CXX)

# Release by default: every figure in docs/benchmarks.md is measured on a Release build.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(METAMER_WERROR "Treat warnings as errors" OFF)
option(METAMER_BENCHMARKS "Build the benchmark programs under bench/" ON)

# Debian 12: TBB's config must come before OpenVDB's Find module, or TBB::tbb is defined twice.
find_package(TBB CONFIG REQUIRED)
list(APPEND CMAKE_MODULE_PATH "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB")
find_package(OpenVDB REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
# OpenImageIO's CMake config points at OpenCV headers; its pkg-config module does not.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
pkg_check_modules(LCMS2 REQUIRED IMPORTED_TARGET lcms2)
# GrabCAD .gcvf jobs are zip archives: read with libzip, written as a stream with minizip
# (export/GcvfZip.h says why). Only minizip's library is linked: its pkg-config include folder
# holds a zip.h of its own, which would hide libzip's; the code includes <minizip/zip.h>.
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(MINIZIP REQUIRED minizip)
# The metamer command's allocator (vdbtools/Allocator.cc says why).
pkg_check_modules(JEMALLOC REQUIRED IMPORTED_TARGET jemalloc)
# PNG chunk CRCs.
find_package(ZLIB REQUIRED)
# SHA-256 of a print's inputs and settings (print/JobIdentity.cc).
pkg_check_modules(NETTLE REQUIRED IMPORTED_TARGET nettle)

add_library(metamer_warnings INTERFACE)
target_compile_options(metamer_warnings INTERFACE -Wall -Wextra -Wno-deprecated-declarations
                       $<$<BOOL:${METAMER_WERROR}>:-Werror>)

add_subdirectory(pipeline)
add_subdirectory(plugins)
add_subdirectory(vdbtools)
include(cmake/MetamerInstall.cmake)
if(METAMER_BENCHMARKS)
    add_subdirectory(bench/color)
    add_subdirectory(bench/distance)
    add_subdirectory(bench/halftone)
    add_subdirectory(bench/export)
    add_subdirectory(bench/proof)
endif()

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
    include(CTest)
    if(BUILD_TESTING)
        add_subdirectory(tests)
    endif()
endif()
