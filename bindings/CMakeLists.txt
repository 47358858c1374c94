# pybind11 module asecli._core: type conversion only, no logic of its own.
# Debian's pybind11 2.10 crashes under NumPy 2; 2.12 or newer is required.
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 2.12 CONFIG REQUIRED)
# No link-time optimisation of the module: the bindings only convert types (the engine
# is an ordinary static library), and LTO of pybind11's templates doubles the build.
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)
pybind11_add_module(_core MODULE module.cpp bind_model.cpp bind_flutter.cpp bind_ase.cpp bind_loops.cpp
                    bind_sim.cpp)
target_link_libraries(_core PRIVATE ase::core ase::sim)
# What computes, for the stage cache: the engine's sources (cpp/, bindings/, the build
# files) and build options, hashed at build time into _core.engine_sources_digest and
# _core.engine_build_options (cmake/engine_fingerprint.cmake).
file(GLOB_RECURSE ASE_FINGERPRINT_SOURCES RELATIVE ${PROJECT_SOURCE_DIR} CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/cpp/*.cpp ${PROJECT_SOURCE_DIR}/cpp/*.hpp
     ${PROJECT_SOURCE_DIR}/bindings/*.cpp ${PROJECT_SOURCE_DIR}/bindings/*.hpp)
list(APPEND ASE_FINGERPRINT_SOURCES CMakeLists.txt cpp/ase/CMakeLists.txt
     cpp/sim/CMakeLists.txt bindings/CMakeLists.txt)
string(TOUPPER "${CMAKE_BUILD_TYPE}" ASE_BUILD_TYPE_UPPER)
set(ASE_FINGERPRINT_OPTIONS "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} | \
${CMAKE_BUILD_TYPE} | ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${ASE_BUILD_TYPE_UPPER}} | \
Eigen ${Eigen3_VERSION} | SUNDIALS ${SUNDIALS_VERSION}")
set(ASE_FINGERPRINT_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/ase_fingerprint.hpp)
add_custom_target(ase_fingerprint
  COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DOUT=${ASE_FINGERPRINT_HEADER}
          "-DOPTIONS=${ASE_FINGERPRINT_OPTIONS}" "-DSOURCES=${ASE_FINGERPRINT_SOURCES}"
          -P ${PROJECT_SOURCE_DIR}/cmake/engine_fingerprint.cmake
  BYPRODUCTS ${ASE_FINGERPRINT_HEADER}
  COMMENT "Hashing the engine sources for the stage cache" VERBATIM)
add_dependencies(_core ase_fingerprint)
target_include_directories(_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# The one version (project() in the top-level CMakeLists.txt, also read by
# scikit-build-core for the distribution metadata) as _core.__version__.
target_compile_definitions(_core PRIVATE ASE_VERSION="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION asecli COMPONENT python)
# The aero tables travel inside the package (asecli/data/aero), which passes their
# folder to the engine; the models and cases beside them serve `asecli synth 1`.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/aero ${PROJECT_SOURCE_DIR}/data/models
        ${PROJECT_SOURCE_DIR}/data/cases DESTINATION asecli/data COMPONENT python)
