add_executable(dem-bench dem_bench.cpp)
target_link_libraries(dem-bench PRIVATE dem_pipeline CLI11::CLI11)
# Time-step sweep with the stability guard (make stress).
add_executable(dem-stress-dt stress_dt_sweep.cpp)
target_link_libraries(dem-stress-dt PRIVATE dem_pipeline CLI11::CLI11)
# What the host gives two threads (vector throughput, cache-line round trip), for make bench.
add_executable(dem-host-check host_check.cpp)
find_package(Threads REQUIRED)
target_link_libraries(dem-host-check PRIVATE CLI11::CLI11 Threads::Threads)
# The two-grain restitution and energy against the time step (docs/reliability.md).
add_executable(dem-restitution restitution_table.cpp)
target_link_libraries(dem-restitution PRIVATE dem_engine CLI11::CLI11)
