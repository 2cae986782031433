# The fabric of a checkpoint's contacts (library for dem-fabric and its tests) and dem-fabric:
# contact roses and the fabric tensor. The tools that inspect, export and archive checkpoints
# (dem-inspect, dem-series, dem-provenance) are the pipeline's (pipeline/tools/).
add_library(dem_analysis fabric.cpp grain_contacts.cpp)
target_include_directories(dem_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dem_analysis PUBLIC dem_pipeline Eigen3::Eigen)

add_executable(dem-fabric dem_fabric.cpp)
target_link_libraries(dem-fabric PRIVATE dem_analysis CLI11::CLI11)
