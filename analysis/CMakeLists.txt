# Tools that read checkpoints: dem-inspect (summary), dem-provenance (lineage show, replay
# verification, archive).
add_executable(dem-inspect dem_inspect.cpp)
target_link_libraries(dem-inspect PRIVATE dem_pipeline CLI11::CLI11)

add_executable(dem-provenance dem_provenance.cpp)
target_link_libraries(dem-provenance PRIVATE dem_pipeline CLI11::CLI11)
