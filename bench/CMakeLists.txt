add_executable(bench_retarget retarget_bench.cc)
target_link_libraries(bench_retarget PRIVATE scanimate::retarget scanimate::sim scanimate::core)
target_compile_definitions(bench_retarget PRIVATE SCANIMATE_SHARED_DATA="${SCANIMATE_SHARED_DATA}")
