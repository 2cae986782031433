add_executable(dem-bench dem_bench.cpp)
target_link_libraries(dem-bench PRIVATE dem_pipeline CLI11::CLI11)
