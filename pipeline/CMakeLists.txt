# Everything around a stage: configuration, checkpoints, hashing, provenance, logging.

# stages/declarations.json, compiled in: the stages and dem-provenance read the same file as
# the make rules, and an edit to it re-runs this configuration.
set(DEM_STAGE_DECLARATIONS ${CMAKE_SOURCE_DIR}/stages/declarations.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${DEM_STAGE_DECLARATIONS})
file(READ ${DEM_STAGE_DECLARATIONS} DEM_STAGE_DECLARATIONS_TEXT)
file(CONFIGURE OUTPUT ${DEM_GENERATED_DIR}/stage_declarations_text.inc
     CONTENT "R\"declarations(@DEM_STAGE_DECLARATIONS_TEXT@)declarations\"\n" @ONLY)
file(GLOB_RECURSE DEM_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dem_pipeline ${DEM_PIPELINE_SOURCES})
target_include_directories(dem_pipeline PUBLIC include)
add_dependencies(dem_pipeline engine_version_stamp)
target_include_directories(dem_pipeline PRIVATE ${DEM_GENERATED_DIR})
target_compile_definitions(dem_pipeline PRIVATE
  DEM_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}"
  DEM_BUILD_FLAGS="${CMAKE_BUILD_TYPE} ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE}")
target_link_libraries(dem_pipeline PUBLIC dem_engine nlohmann_json::nlohmann_json spdlog::spdlog CLI11::CLI11
  ${HDF5_C_LIBRARIES} OpenSSL::Crypto)
target_include_directories(dem_pipeline PUBLIC ${HDF5_INCLUDE_DIRS})

# dem-config: the experiment schema for users (key reference, JSON Schema, a resolved file).
add_executable(dem-config tools/dem_config.cpp)
target_link_libraries(dem-config PRIVATE dem_pipeline CLI11::CLI11)

# The tools that read checkpoints for users and for the studies: dem-inspect (summary),
# dem-series (the lineage's series as CSV), dem-provenance (lineage, replay verification,
# archive).
add_executable(dem-inspect tools/dem_inspect.cpp)
target_link_libraries(dem-inspect PRIVATE dem_pipeline CLI11::CLI11)

add_executable(dem-series tools/dem_series.cpp)
target_link_libraries(dem-series PRIVATE dem_pipeline CLI11::CLI11)

add_executable(dem-provenance tools/dem_provenance.cpp)
target_link_libraries(dem-provenance PRIVATE dem_pipeline CLI11::CLI11)
