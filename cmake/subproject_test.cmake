# ctest driver: the build hygiene a consumer sees. (1) ase included with add_subdirectory()
# by an outer project configures without GoogleTest, defines no test or example targets and
# leaves the parent's build type alone; (2) ase as the top-level project with tests asked
# for and GoogleTest missing stops at configure time with a message that says what to do.
#   -DSOURCE_DIR=<ase source> -DBINARY_DIR=<scratch parent> -DGENERATOR=<generator>
set(outer ${BINARY_DIR}/subproject_src)
set(build ${BINARY_DIR}/subproject_build)
set(top ${BINARY_DIR}/no_gtest_build)
file(REMOVE_RECURSE ${outer} ${build} ${top})
file(MAKE_DIRECTORY ${outer})
file(WRITE ${outer}/CMakeLists.txt "cmake_minimum_required(VERSION 3.20)
project(outer LANGUAGES CXX)
add_subdirectory(\"${SOURCE_DIR}\" ase)
foreach(t ase_tests sim_tests ase_sim_stepping ase_c_example)
  if(TARGET \${t})
    message(FATAL_ERROR \"ase as a subproject defined the target \${t}\")
  endif()
endforeach()
if(NOT TARGET ase::sim OR NOT TARGET ase::core)
  message(FATAL_ERROR \"ase as a subproject: no ase::core / ase::sim\")
endif()
if(ASE_BUILD_TESTS OR ASE_BUILD_EXAMPLES)
  message(FATAL_ERROR \"ase as a subproject: tests/examples on by default\")
endif()
if(CMAKE_BUILD_TYPE)
  message(FATAL_ERROR \"ase as a subproject set the parent's build type \${CMAKE_BUILD_TYPE}\")
endif()
")
set(clean_env ${CMAKE_COMMAND} -E env --unset=CMAKE_BUILD_TYPE)
execute_process(COMMAND ${clean_env} ${CMAKE_COMMAND} -S ${outer} -B ${build} -G ${GENERATOR}
                        -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ase as a subproject without GoogleTest failed to configure (${rc}):\n${err}")
endif()

execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${top} -G ${GENERATOR}
                        -DASE_BUILD_TESTS=ON -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "ASE_BUILD_TESTS is ON but GoogleTest was not found"
   OR NOT err MATCHES "libgtest-dev" OR NOT err MATCHES "-DASE_BUILD_TESTS=OFF")
  message(FATAL_ERROR "expected a configure error naming GoogleTest, libgtest-dev and "
                      "-DASE_BUILD_TESTS=OFF, got ${rc}:\n${err}")
endif()
file(REMOVE_RECURSE ${outer} ${build} ${top})
message(STATUS "subproject: configures without GoogleTest, no test targets; top level: clear GoogleTest message")
