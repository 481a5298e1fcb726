# bench_halftone: the layered halftoner's benchmark (not a test). Added from the top level with
# add_subdirectory(bench/halftone).
add_executable(bench_halftone bench_halftone.cc)
target_link_libraries(bench_halftone PRIVATE metamer::pipeline metamer_warnings)
