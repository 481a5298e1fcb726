# bench_link: the colour lookup table's benchmark (not a test): round trip, banding, speed.
# Added from the top level with add_subdirectory(bench/color).
add_executable(bench_link bench_link.cc)
target_link_libraries(bench_link PRIVATE metamer::pipeline PkgConfig::LCMS2 metamer_warnings)
