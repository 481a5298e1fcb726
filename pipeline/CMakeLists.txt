# metamer::pipeline — the library. One folder per stage; sources are picked up per folder so a
# new file in a stage needs no edit here. Stages depend one way (docs/design.md, its layout).
set(METAMER_STAGES core io voxelize layout slab color halftone export proof print)
set(sources)
foreach(stage IN LISTS METAMER_STAGES)
    file(GLOB stage_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}/*.cc)
    list(APPEND sources ${stage_sources})
endforeach()

configure_file(core/Version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/metamer/core/Version.h @ONLY)

add_library(metamer_pipeline STATIC ${sources})
add_library(metamer::pipeline ALIAS metamer_pipeline)
target_include_directories(metamer_pipeline PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(metamer_pipeline
    PUBLIC OpenVDB::openvdb TBB::tbb glm::glm nlohmann_json::nlohmann_json
    PRIVATE OpenMeshCore PkgConfig::OIIO PkgConfig::LCMS2 PkgConfig::LIBZIP ${MINIZIP_LINK_LIBRARIES} ZLIB::ZLIB
            PkgConfig::NETTLE fmt::fmt
            Threads::Threads metamer_warnings)
target_compile_definitions(metamer_pipeline PRIVATE _USE_MATH_DEFINES)
