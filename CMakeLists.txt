cmake_minimum_required(VERSION 3.20)
project(sanddem VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(DEM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# The contact kernel runs in vectors as wide as the machine has (AVX-512: 8 pairs at once);
# the width changes the speed, never a result, so native tuning is the default.
option(DEM_NATIVE "Tune for the build machine (-march=native)" ON)

# -O3 without -ffast-math: the engine promises bit-reproducible results, and
# fast-math lets the compiler reassociate sums differently per build. No contraction into
# fused multiply-adds either, so a native build gives the bits of a generic one.
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
add_compile_options(-Wall -Wextra -ffp-contract=off)
if(DEM_NATIVE)
  add_compile_options(-march=native)
endif()
if(DEM_SANITIZE)
  # -O1 with line tables only: the sanitized build exists to run the tests once in CI, and at
  # -O2 -g it took 10 of CI's 15 minutes to compile (the contact kernel alone 105 s).
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
                      -O1 -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenSSL REQUIRED)
find_package(GTest REQUIRED)

# Engine version string recorded in provenance: git commit plus a dirty flag, stamped at every
# build (cmake/write_engine_version.cmake).
set(DEM_GENERATED_DIR ${CMAKE_BINARY_DIR}/generated)
add_custom_target(engine_version_stamp
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
                          -DOUTPUT=${DEM_GENERATED_DIR}/engine_version.inc
                          -P ${CMAKE_SOURCE_DIR}/cmake/write_engine_version.cmake
                  BYPRODUCTS ${DEM_GENERATED_DIR}/engine_version.inc
                  COMMENT "Stamping the engine version")

enable_testing()
add_subdirectory(engine)
add_subdirectory(pipeline)
add_subdirectory(stages)
add_subdirectory(analysis)
add_subdirectory(bench)
add_subdirectory(tests)
