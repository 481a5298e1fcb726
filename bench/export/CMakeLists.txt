# bench_export: printer-job export benchmark (not a test; results go to the report /
# docs/benchmarks.md). Added from the top level with add_subdirectory(bench/export).
add_executable(bench_export bench_export.cc)
target_link_libraries(bench_export PRIVATE metamer::pipeline metamer_warnings)
