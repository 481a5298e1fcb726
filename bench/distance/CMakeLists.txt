# bench_distance: the slice stream's benchmark (not a test; results go to docs/benchmarks.md).
# Added from the top level with add_subdirectory(bench/distance).
add_executable(bench_distance bench_distance.cc)
target_link_libraries(bench_distance PRIVATE metamer::pipeline metamer_warnings)
target_compile_definitions(bench_distance PRIVATE _USE_MATH_DEFINES)
