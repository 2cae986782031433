# Tools that read checkpoints: dem-inspect (summary), dem-provenance (lineage show, replay
# verification, archive).
add_executable(dem-inspect dem_inspect.cpp)
target_link_libraries(dem-inspect PRIVATE dem_pipeline CLI11::CLI11)

add_executable(dem-provenance dem_provenance.cpp)
target_link_libraries(dem-provenance PRIVATE dem_pipeline CLI11::CLI11)

# Fabric and lineage-series tables (library for the tools and their tests), dem-series and
# dem-fabric.
add_library(dem_analysis fabric.cpp checkpoint_tables.cpp)
target_include_directories(dem_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dem_analysis PUBLIC dem_pipeline Eigen3::Eigen)

add_executable(dem-series dem_series.cpp)
target_link_libraries(dem-series PRIVATE dem_analysis CLI11::CLI11)

add_executable(dem-fabric dem_fabric.cpp)
target_link_libraries(dem-fabric PRIVATE dem_analysis CLI11::CLI11)
