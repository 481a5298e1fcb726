# The metamer command: main.cc dispatches, one file per tool.
file(GLOB tool_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(metamer ${tool_sources})
target_link_libraries(metamer PRIVATE metamer::pipeline metamer::plugins nlohmann_json::nlohmann_json
                      PkgConfig::JEMALLOC fmt::fmt metamer_warnings)
