# bench_proof: the soft proof's speed (not a test): time per path and noise of a few scenes.
# Added from the top level with add_subdirectory(bench/proof).
add_executable(bench_proof bench_proof.cc)
target_link_libraries(bench_proof PRIVATE metamer::pipeline metamer_warnings)
