# ase::sim — time-domain simulation of the AE/ASE loop with freeplay (SUNDIALS CVODE and
# an exact matrix-exponential path). Depends on ase::core; the only target using SUNDIALS.
find_package(SUNDIALS 6.4...<7 REQUIRED CONFIG)
# Its version is part of the engine fingerprint of the stage cache (bindings/).
set(SUNDIALS_VERSION ${SUNDIALS_VERSION} PARENT_SCOPE)

# Debian's SUNDIALS 6.4 exports only the *_shared / *_static targets; newer releases add
# the plain names. Use the plain ones where they exist. (The integrator factors its
# Newton matrix itself, so no SUNDIALS matrix or linear-solver module is needed.)
# Debian's 6.4.1+dfsg1-3 libraries are compiled without optimisation; a SUNDIALS built
# with -O2/-O3 (SUNDIALS_DIR=<prefix>/lib/cmake/sundials) makes CVODE runs ~1.5x faster.
set(ASE_SUNDIALS_LIBS)
foreach(component cvode nvecserial)
  if(TARGET SUNDIALS::${component})
    list(APPEND ASE_SUNDIALS_LIBS SUNDIALS::${component})
  elseif(TARGET SUNDIALS::${component}_shared)
    list(APPEND ASE_SUNDIALS_LIBS SUNDIALS::${component}_shared)
  else()
    list(APPEND ASE_SUNDIALS_LIBS SUNDIALS::${component}_static)
  endif()
endforeach()

add_library(ase_sim STATIC
  src/controller_file.cpp
  src/cvode_integrator.cpp
  src/exact_integrator.cpp
  src/freeplay_system.cpp
  src/metrics.cpp
  src/simulation.cpp
)
add_library(ase::sim ALIAS ase_sim)
set_target_properties(ase_sim PROPERTIES EXPORT_NAME sim OUTPUT_NAME ase_sim)
target_include_directories(ase_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# SUNDIALS stays out of the public headers; a static library still carries it as a
# link dependency, so the installed config finds SUNDIALS again.
target_link_libraries(ase_sim PUBLIC ase::core PRIVATE ${ASE_SUNDIALS_LIBS})
# nlohmann-json (the controller-file reader) is header-only and private to
# controller_file.cpp: BUILD_INTERFACE keeps it out of the exported link interface, so
# consumers of the installed package need neither the headers nor a find_dependency.
find_package(nlohmann_json 3.10 REQUIRED CONFIG)
target_link_libraries(ase_sim PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_compile_features(ase_sim PUBLIC cxx_std_17)
target_compile_options(ase_sim PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

install(TARGETS ase_sim EXPORT aseTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
install(DIRECTORY include/ase DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)
