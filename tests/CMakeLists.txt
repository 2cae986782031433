include(GoogleTest)
# ctest -j runs tests side by side, each with as many OpenMP threads as cores: a thread that
# spins at a barrier while its partner waits for a core wastes its time slice (the two-thread
# determinism test took 10 s instead of 0.35 s on a busy machine). Passive waiting sleeps.
set(dem_test_environment "OMP_WAIT_POLICY=PASSIVE")
# One test executable per folder; every *_test.cpp in it is compiled in.
function(dem_test_folder name folder)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cpp)
  if(sources)
    add_executable(${name} ${sources})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
    target_compile_definitions(${name} PRIVATE DEM_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
      DEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" DEM_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
    gtest_discover_tests(${name} TEST_PREFIX "${folder}." DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS ${folder} ENVIRONMENT ${dem_test_environment})
  endif()
endfunction()

dem_test_folder(engine_tests engine dem_engine)
# GCC 12 with AVX-512 warns inside its own intrinsics header where Eigen's Householder code
# (behind Quaternion::FromTwoVectors) is inlined: a known false positive (`__m512d __Y = __Y`).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(engine/contact_law_test.cpp PROPERTIES COMPILE_OPTIONS
                              -Wno-maybe-uninitialized)
endif()
dem_test_folder(pipeline_tests pipeline dem_pipeline)

# The whole DAG on a tiny specimen, driven through make as a user would.
add_test(NAME e2e.tiny_dag
         COMMAND bash ${CMAKE_SOURCE_DIR}/tests/e2e/tiny_dag.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(e2e.tiny_dag PROPERTIES LABELS e2e TIMEOUT 900 RUN_SERIAL TRUE
                     ENVIRONMENT ${dem_test_environment})
# A side study (make rate-ladder on tiny) killed with SIGKILL, make and stage together, then
# run again: finished points are kept, the killed one leaves nothing, the tables equal an
# uninterrupted run's.
add_test(NAME e2e.study_interrupt
         COMMAND bash ${CMAKE_SOURCE_DIR}/tests/e2e/study_interrupt.sh ${CMAKE_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR})
set_tests_properties(e2e.study_interrupt PROPERTIES LABELS e2e TIMEOUT 600 RUN_SERIAL TRUE
                     ENVIRONMENT ${dem_test_environment})
# SIGKILL mid-DAG, a full disk, an impossible output folder, damaged inputs.
add_test(NAME e2e.faults
         COMMAND bash ${CMAKE_SOURCE_DIR}/tests/e2e/faults.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(e2e.faults PROPERTIES LABELS e2e TIMEOUT 600 RUN_SERIAL TRUE
                     ENVIRONMENT ${dem_test_environment})
# The edge scenes of the schema at the default step (frictionless and without rolling
# resistance to the densest packing, the densest then Table 1) and two random scenes, through
# generation, consolidation and shear; make fuzz-scenes runs hundreds.
add_test(NAME e2e.fuzz_scenes
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/e2e/fuzz_scenes.py
                 --bin ${CMAKE_BINARY_DIR}/bin --config ${CMAKE_SOURCE_DIR}/experiments/tiny.json
                 --work ${CMAKE_BINARY_DIR}/fuzz-scenes-test --named 3 --jobs 2)
set_tests_properties(e2e.fuzz_scenes PROPERTIES LABELS e2e TIMEOUT 900 RUN_SERIAL TRUE
                     ENVIRONMENT ${dem_test_environment})
# Two random scenes through the harness. The closure limit is the collisions' integration error
# of a weakly damped frictionless collapse at the default step, up to 0.044 measured
# (docs/reliability.md, Known limits): random scene 2 of this seed (beta_n 0.17, beta_s 0)
# closes to 0.0203. The named scenes above are held to 0.02.
add_test(NAME e2e.fuzz_scenes_random
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/e2e/fuzz_scenes.py
                 --bin ${CMAKE_BINARY_DIR}/bin --config ${CMAKE_SOURCE_DIR}/experiments/tiny.json
                 --work ${CMAKE_BINARY_DIR}/fuzz-scenes-random-test --scenes 2 --seed 7
                 --jobs 2 --closure 0.05)
set_tests_properties(e2e.fuzz_scenes_random PROPERTIES LABELS e2e TIMEOUT 900 RUN_SERIAL TRUE
                     ENVIRONMENT ${dem_test_environment})
# dem-cyclic's ends of control 'stress': the count of cycles, the residual strain of [a], and
# the cycle limit of the latter (tiny, seconds).
add_test(NAME e2e.cyclic_end
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/e2e/cyclic_end_test.py
                 ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(e2e.cyclic_end PROPERTIES LABELS e2e TIMEOUT 300
                     ENVIRONMENT ${dem_test_environment})
# make onset-rate-check's tables on real stages: tiny's cyclic stage to initial liquefaction
# for three seeds at two rates, paired by seed (seconds).
add_test(NAME e2e.onset_rate_check
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/e2e/onset_rate_check_test.py
                 ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(e2e.onset_rate_check PROPERTIES LABELS e2e TIMEOUT 300
                     ENVIRONMENT ${dem_test_environment})
# make ensemble EXP=tiny with two seeds (the whole DAG twice, figures, the ensemble's tables).
add_test(NAME e2e.ensemble
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/e2e/ensemble_test.py
                 ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(e2e.ensemble PROPERTIES LABELS e2e TIMEOUT 600 RUN_SERIAL TRUE
                     ENVIRONMENT ${dem_test_environment})
# make ensemble-rate-check EXP=tiny: the two seeds again with the cyclic stage and with the
# monotonic shears at half their rates, paired by seed (rate_check.csv).
add_test(NAME e2e.ensemble_rate_check
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/e2e/ensemble_rate_check_test.py
                 ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(e2e.ensemble_rate_check PROPERTIES LABELS e2e TIMEOUT 900 RUN_SERIAL TRUE
                     ENVIRONMENT ${dem_test_environment})
dem_test_folder(analysis_tests analysis dem_pipeline dem_analysis)
# The analysis tests run the tools and the stages as programs.
if(TARGET analysis_tests)
  add_dependencies(analysis_tests dem-series dem-fabric dem-inspect dem-specimen dem-consolidate
                   dem-cyclic dem-shear dem-run)
endif()
# The stability-guard stage tests run these stages as programs; the schema tests below run
# dem-config.
if(TARGET pipeline_tests)
  add_dependencies(pipeline_tests dem-specimen dem-consolidate dem-run dem-config)
endif()
# The key reference in docs/user-guide.md and experiments/experiment.schema.json are
# dem-config's output (make docs-reference); a schema change without regenerating them fails
# here.
add_test(NAME pipeline.generated_reference_in_sync
         COMMAND bash ${CMAKE_SOURCE_DIR}/tests/pipeline/generated_reference_test.sh
                 ${CMAKE_SOURCE_DIR} $<TARGET_FILE_DIR:dem-config>)
set_tests_properties(pipeline.generated_reference_in_sync PROPERTIES LABELS pipeline)
# The shipped experiments against the JSON Schema, and the schema against resolve() (through
# dem-config --resolve) on broken copies, with Debian's interpreter and python3-jsonschema.
add_test(NAME pipeline.experiment_schema
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/pipeline/experiment_schema_test.py
                 $<TARGET_FILE:dem-config>)
set_tests_properties(pipeline.experiment_schema PROPERTIES LABELS pipeline)
# A script test of analysis/ that needs nothing but Debian's interpreter:
# tests/analysis/<name>_test.py as analysis.<name>.
function(dem_analysis_script_test name)
  add_test(NAME analysis.${name}
           COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/analysis/${name}_test.py)
  set_tests_properties(analysis.${name} PROPERTIES LABELS analysis)
endfunction()
# The report generator's pure helpers (arcs, sign changes).
dem_analysis_script_test(report_helpers)
dem_analysis_script_test(seed_spread)
dem_analysis_script_test(ensemble)
dem_analysis_script_test(ensemble_density)
dem_analysis_script_test(seed_in_ensemble)
dem_analysis_script_test(ensemble_rate_check)
dem_analysis_script_test(onset_rate_check)
dem_analysis_script_test(rate_check)
dem_analysis_script_test(rate_ladder)
dem_analysis_script_test(stage_rates)
dem_analysis_script_test(bench_accuracy)
dem_analysis_script_test(dashpot_diagnostics)
dem_analysis_script_test(experiment_stamps)
dem_analysis_script_test(sweep)
# The XDMF sidecar as a real reader (meshio) sees it, against dem-inspect's contact counts. It
# runs the stage binaries, which `make test` builds before ctest starts.
add_test(NAME analysis.xdmf_contacts
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/analysis/xdmf_contacts_test.py
                 ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(analysis.xdmf_contacts PROPERTIES LABELS analysis TIMEOUT 600
                     ENVIRONMENT ${dem_test_environment})
# make modulus-curve-only on the tiny experiment (stage binaries through make) and the curve
# helpers against closed forms.
add_test(NAME analysis.modulus_curve
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/analysis/modulus_curve_test.py
                 ${CMAKE_BINARY_DIR})
set_tests_properties(analysis.modulus_curve PROPERTIES LABELS analysis TIMEOUT 600
                     ENVIRONMENT ${dem_test_environment})
# The side studies' points, overrides and make rules (pipeline/make/study.py; dem-config only).
add_test(NAME analysis.study
         COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/analysis/study_test.py
                 ${CMAKE_BINARY_DIR})
set_tests_properties(analysis.study PROPERTIES LABELS analysis)
dem_analysis_script_test(recovery_check)
dem_analysis_script_test(liquefaction_curve)
dem_analysis_script_test(density_range)
dem_analysis_script_test(stage_timeline)
dem_analysis_script_test(publish_reproduction)
