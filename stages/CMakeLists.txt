# One executable per loading stage; each is a protocol on top of the engine, wired by the
# pipeline's stage_main.
file(GLOB DEM_STAGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dem_*.cpp)
foreach(source ${DEM_STAGE_SOURCES})
  get_filename_component(stem ${source} NAME_WE)
  string(REPLACE "_" "-" exe ${stem})
  add_executable(${exe} ${source})
  target_link_libraries(${exe} PRIVATE dem_pipeline)
endforeach()
