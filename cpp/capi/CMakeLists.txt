# ase::c — the C API (include/ase/ase.h, docs/c-api.md) over ase::sim::Simulator: a
# shared library holding the engine, so a C program links it alone. The same objects
# go into the FMU binary (cpp/fmu).
add_library(ase_capi_objects OBJECT src/capi.cpp src/sim_options_toml.cpp)
target_include_directories(ase_capi_objects PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# toml++ header-only for the options text, as in ase::core.
# toml_document.hpp: the engine's one toml++ configuration and parse (private header).
target_include_directories(ase_capi_objects PRIVATE ${TOMLPP_INCLUDE_DIR}
                           ${PROJECT_SOURCE_DIR}/cpp/ase/src)
target_link_libraries(ase_capi_objects PUBLIC ase::sim)
target_compile_definitions(ase_capi_objects PRIVATE ASE_VERSION="${PROJECT_VERSION}")
# Only the ase_* functions leave the shared libraries (ase.h marks them).
set_target_properties(ase_capi_objects PROPERTIES CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_compile_options(ase_capi_objects PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

add_library(ase_c SHARED $<TARGET_OBJECTS:ase_capi_objects>)
add_library(ase::c ALIAS ase_c)
set_target_properties(ase_c PROPERTIES EXPORT_NAME c OUTPUT_NAME ase_c
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(ase_c PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ase_c PRIVATE ase::sim)
# The engine's static libraries stay inside (their C++ symbols are not exported).
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_link_options(ase_c PRIVATE -Wl,--exclude-libs,ALL
    -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports.map)
  set_property(TARGET ase_c APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exports.map)
endif()

install(TARGETS ase_c EXPORT aseTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT dev)
install(FILES include/ase/ase.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/ase COMPONENT dev)
