# ctest driver: install ase into a scratch prefix and build/run examples/consumer.
# The aero tables are found from the installation only: through ASE_DATA_DIR set to the
# config's ase_DATA_DIR, or, with no variable, beside an executable in <prefix>/bin.
set(prefix ${BINARY_DIR}/consumer_prefix)
set(build ${BINARY_DIR}/consumer_build)
file(REMOVE_RECURSE ${prefix} ${build})
set(models ${SOURCE_DIR}/data/models)
set(no_env ${CMAKE_COMMAND} -E env --unset=ASE_DATA_DIR)
foreach(step
    "${CMAKE_COMMAND};--install;${BINARY_DIR};--prefix;${prefix};--component;dev"
    # nlohmann-json is private to the engine: a consumer must not need it.
    "${CMAKE_COMMAND};-S;${SOURCE_DIR}/examples/consumer;-B;${build};-G;${GENERATOR};-DCMAKE_PREFIX_PATH=${prefix};-DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON"
    "${CMAKE_COMMAND};--build;${build}"
    "${no_env};${build}/ase_consumer;${models}/model1.toml"
    # ase::sim: a controller file read in C++ and closed on Model 1 (CVODE, SUNDIALS found
    # again through the installed config).
    "${no_env};${build}/ase_consumer;${models}/model1.toml;${SOURCE_DIR}/data/controllers/case01-K.reduced.json"
    # Model 2 (compressible, M 0.5) needs the Mazelsky-Drischler tables.
    "${CMAKE_COMMAND};-E;env;ASE_DATA_DIR=${prefix}/share/ase;${build}/ase_consumer;${models}/model2.toml"
    "${CMAKE_COMMAND};-E;copy;${build}/ase_consumer;${prefix}/bin/ase_consumer"
    "${no_env};${prefix}/bin/ase_consumer;${models}/model2.toml")
  execute_process(COMMAND ${step} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer example step failed (${rc}): ${step}")
  endif()
endforeach()

# Outside the prefix and without ASE_DATA_DIR there is nothing to find: exit 2 (bad
# input) with a message naming the places tried.
execute_process(COMMAND ${no_env} ${build}/ase_consumer ${models}/model2.toml
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "ASE_DATA_DIR" OR NOT err MATCHES "share/ase/aero")
  message(FATAL_ERROR "expected exit 2 naming ASE_DATA_DIR and share/ase/aero, got ${rc}: ${err}")
endif()

# The C API from the same installation: examples/c_api, a C program linking ase::c only.
set(c_build ${BINARY_DIR}/consumer_c_build)
file(REMOVE_RECURSE ${c_build})
foreach(step
    "${CMAKE_COMMAND};-S;${SOURCE_DIR}/examples/c_api;-B;${c_build};-G;${GENERATOR};-DCMAKE_PREFIX_PATH=${prefix}"
    "${CMAKE_COMMAND};--build;${c_build}"
    "${no_env};${c_build}/ase_c_example;${models}/model1.toml;2")
  execute_process(COMMAND ${step} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "C API consumer step failed (${rc}): ${step}")
  endif()
endforeach()
