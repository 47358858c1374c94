# FMI 2.0 co-simulation binary (docs/fmu.md): one shared library, asecli_sim.so (the
# FMUs' modelIdentifier), serving every FMU `asecli export-fmu` assembles. It must run
# where asecli is not installed, so the engine, SUNDIALS and the C++ runtime are linked
# in statically; only the C library (and libm) remain dynamic.
# The FMI headers are vendored (third_party/fmi2, BSD-2-Clause): a fresh clone builds
# without FMPy, which only the tests need.
add_library(asecli_sim SHARED src/fmu.cpp $<TARGET_OBJECTS:ase_capi_objects>)
set_target_properties(asecli_sim PROPERTIES PREFIX "" OUTPUT_NAME asecli_sim
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(asecli_sim PRIVATE include ${PROJECT_SOURCE_DIR}/third_party/fmi2
  ${TOMLPP_INCLUDE_DIR})
target_link_libraries(asecli_sim PRIVATE ase_capi_objects ase::sim)
target_compile_options(asecli_sim PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
# SUNDIALS: the static archives (Debian ships them, position-independent) ahead of the
# shared ones ase::sim names, and --as-needed so that no libsundials_*.so is recorded.
# (Imported targets are directory-scoped: find SUNDIALS here too.)
find_package(SUNDIALS 6.4...<7 REQUIRED CONFIG)
set(ASE_FMU_SUNDIALS)
foreach(component cvode nvecserial generic)
  if(TARGET SUNDIALS::${component}_static)
    list(APPEND ASE_FMU_SUNDIALS SUNDIALS::${component}_static)
  endif()
endforeach()
if(NOT ASE_FMU_SUNDIALS)
  message(WARNING "SUNDIALS has no static libraries here: the FMU binary will need "
                  "libsundials_cvode.so on the target machine (docs/fmu.md)")
endif()
target_link_libraries(asecli_sim PRIVATE ${ASE_FMU_SUNDIALS})
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(asecli_sim PRIVATE -Wl,--as-needed -Wl,--exclude-libs,ALL
    -Wl,-z,defs -static-libstdc++ -static-libgcc
    -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports.map)
  set_property(TARGET asecli_sim APPEND PROPERTY LINK_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/exports.map)
endif()
if(ASE_BUILD_PYTHON)
  # Inside the Python package as data: `asecli export-fmu` copies it into the FMU.
  install(TARGETS asecli_sim LIBRARY DESTINATION asecli/fmu COMPONENT python)
endif()
if(ASE_BUILD_PYTHON)
  # The FMI headers' licence travels with every FMU (documentation/licenses/).
  install(FILES ${PROJECT_SOURCE_DIR}/third_party/fmi2/LICENSE.txt DESTINATION asecli/fmu
          RENAME FMI2-LICENSE.txt COMPONENT python)
endif()
