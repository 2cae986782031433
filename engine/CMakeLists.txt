add_library(dem_engine
  src/material.cpp
  src/particles.cpp
  src/neighbor_search.cpp
  src/scene.cpp
  src/spatial_sort.cpp
  src/contact_history.cpp
  src/pair_list_build.cpp
  src/thread_plan.cpp
  src/force_loop.cpp
  src/integration.cpp
  src/time_step.cpp
  src/thread_balance.cpp
  src/measure.cpp
  src/reference_kernel.cpp
  src/boundary_control.cpp
  src/stability_guard.cpp
)
target_include_directories(dem_engine PUBLIC include)
target_link_libraries(dem_engine PUBLIC Eigen3::Eigen)
if(OpenMP_CXX_FOUND)
  target_link_libraries(dem_engine PUBLIC OpenMP::OpenMP_CXX)
endif()
