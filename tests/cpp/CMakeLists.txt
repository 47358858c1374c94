find_package(GTest QUIET)
if(NOT GTest_FOUND)
  message(FATAL_ERROR "ASE_BUILD_TESTS is ON but GoogleTest was not found. Install it "
    "(Debian: apt-get install libgtest-dev), or name its prefix in CMAKE_PREFIX_PATH or "
    "GTest_ROOT, or configure with -DASE_BUILD_TESTS=OFF to build the libraries only.")
endif()
include(GoogleTest)

# The engine compiles in no data path: build-tree tests get the source tree's tables
# through the environment, as a user of an uninstalled build would.
set(ASE_TEST_ENVIRONMENT "ASE_DATA_DIR=${PROJECT_SOURCE_DIR}/data")

add_executable(ase_tests
  test_atmosphere.cpp
  test_data_dir.cpp
  test_model.cpp
  test_aero.cpp
  test_lft.cpp
  test_ase_plant.cpp
  test_closed_loop.cpp
  test_flutter.cpp
  test_pk.cpp
  test_lco.cpp
  test_indicial.cpp
  test_subsonic.cpp
  test_supersonic.cpp
  test_compressible.cpp
  test_loop_search.cpp
  test_loop_frequency.cpp
  test_modes.cpp
  test_beam.cpp
  test_beam_aero.cpp
  test_aero_reduction.cpp
  test_modal_file.cpp
  test_fin_shaft.cpp
)
target_link_libraries(ase_tests PRIVATE ase::core GTest::gtest_main)
# Two batches per binary keep both cores busy; file-local helpers must not share names
# across test files (shared ones live in test_helpers.hpp).
set_target_properties(ase_tests PROPERTIES UNITY_BUILD ${ASE_UNITY_TESTS}
                                           UNITY_BUILD_BATCH_SIZE 10)
# test_loop_search.cpp also checks the private sign-change finder (cpp/ase/src/root_find.hpp).
target_include_directories(ase_tests PRIVATE ${PROJECT_SOURCE_DIR}/cpp/ase/src)
target_compile_definitions(ase_tests PRIVATE ASE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
gtest_discover_tests(ase_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${ASE_TEST_ENVIRONMENT}")

# The installed package works for an outside consumer: install to a scratch
# prefix, configure and build examples/consumer against it, run it.
add_test(NAME consumer_example
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DBINARY_DIR=${PROJECT_BINARY_DIR}
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${PROJECT_SOURCE_DIR}/cmake/consumer_test.cmake)

# A project including ase with add_subdirectory() gets no tests and needs no GoogleTest;
# tests asked for without GoogleTest: a configure error that says what to do.
add_test(NAME build_hygiene
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DBINARY_DIR=${PROJECT_BINARY_DIR}
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${PROJECT_SOURCE_DIR}/cmake/subproject_test.cmake)

# No absolute source or build path in the installed static libraries (the Python
# module is checked by tests/python/test_packaging.py).
add_test(NAME installed_libraries_relocatable
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DBINARY_DIR=${PROJECT_BINARY_DIR}
    -P ${PROJECT_SOURCE_DIR}/cmake/no_build_paths_test.cmake)

# Simulation engine (ase::sim, SUNDIALS CVODE and the exact path).
add_executable(sim_tests
  test_sim.cpp
  test_sim_closed_loop.cpp
  test_sim_events.cpp
  test_sim_stops.cpp
  test_sim_faults.cpp
  test_controller_file.cpp
)
target_link_libraries(sim_tests PRIVATE ase::sim GTest::gtest_main)
set_target_properties(sim_tests PROPERTIES UNITY_BUILD ${ASE_UNITY_TESTS}
                                           UNITY_BUILD_BATCH_SIZE 4)
target_compile_definitions(sim_tests PRIVATE ASE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
gtest_discover_tests(sim_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${ASE_TEST_ENVIRONMENT}")
# Harness-grade stepping (allocation-free ticks, state blobs, set_flight): its own binary,
# because it replaces the global operator new/delete to count allocations.
add_executable(sim_realtime_tests test_sim_realtime.cpp)
target_link_libraries(sim_realtime_tests PRIVATE ase::sim GTest::gtest_main)
target_compile_definitions(sim_realtime_tests PRIVATE ASE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
gtest_discover_tests(sim_realtime_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${ASE_TEST_ENVIRONMENT}")
# examples/sim_stepping: a harness tick loop with its own PD controller in Loop::Plant,
# checked against the library's closed loop with the same PD (10 s of Model 1).
if(TARGET ase_sim_stepping)
  add_test(NAME sim_stepping_example
    COMMAND ase_sim_stepping ${PROJECT_SOURCE_DIR}/data/models/model1.toml 10)
  set_tests_properties(sim_stepping_example PROPERTIES ENVIRONMENT "${ASE_TEST_ENVIRONMENT}")
endif()

# bench/cpp/tick_latency.cpp (bench/run's engine-only tick benchmark) runs: a short
# scenario, its repeated runs and the unprepared path agreeing (no timing is checked).
if(TARGET ase_tick_latency)
  add_test(NAME tick_latency_bench
    COMMAND ase_tick_latency ${PROJECT_SOURCE_DIR}/data/models/model1.toml --t-end 0.4
            --repeats 2)
  set_tests_properties(tick_latency_bench PROPERTIES ENVIRONMENT "${ASE_TEST_ENVIRONMENT}")
endif()

# C API (ase::c, include/ase/ase.h) and its C example (built with the C compiler).
add_executable(capi_tests test_capi.cpp)
target_link_libraries(capi_tests PRIVATE ase::c ase::sim GTest::gtest_main)
target_compile_definitions(capi_tests PRIVATE ASE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  ASE_VERSION="${PROJECT_VERSION}")
gtest_discover_tests(capi_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "${ASE_TEST_ENVIRONMENT}")
if(TARGET ase_c_example)
  add_test(NAME c_api_example
    COMMAND ase_c_example ${PROJECT_SOURCE_DIR}/data/models/model1.toml 10)
  set_tests_properties(c_api_example PROPERTIES ENVIRONMENT "${ASE_TEST_ENVIRONMENT}")
endif()
