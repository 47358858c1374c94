# ctest driver: install ase into a scratch prefix and fail if any installed file (the
# static libraries, headers, CMake package files, data) contains the absolute source or
# build directory, i.e. anything that would break when the tree is moved or deleted.
set(prefix ${BINARY_DIR}/relocatable_prefix)
file(REMOVE_RECURSE ${prefix})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BINARY_DIR} --prefix ${prefix}
                        --component dev
                OUTPUT_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install into ${prefix} failed (${rc})")
endif()

# CMake regex syntax: escape the special characters of a literal path.
function(literal_regex out text)
  string(REGEX REPLACE "([][.*+?^$|()\\\\])" "\\\\\\1" text "${text}")
  set(${out} "${text}" PARENT_SCOPE)
endfunction()
literal_regex(source_re "${SOURCE_DIR}")
literal_regex(binary_re "${BINARY_DIR}")

file(GLOB_RECURSE installed LIST_DIRECTORIES false ${prefix}/*)
set(libraries 0)
set(offenders)
foreach(f IN LISTS installed)
  if(f MATCHES "\\.a$")
    math(EXPR libraries "${libraries} + 1")
  endif()
  file(STRINGS "${f}" hits REGEX "(${source_re}|${binary_re})")
  if(hits)
    list(GET hits 0 first)
    list(APPEND offenders "${f}: ${first}")
  endif()
endforeach()
if(libraries LESS 2)
  message(FATAL_ERROR "expected libase_core.a and libase_sim.a under ${prefix}, found ${libraries}")
endif()
if(offenders)
  list(JOIN offenders "\n  " text)
  message(FATAL_ERROR "installed files contain the source or build path:\n  ${text}")
endif()
list(LENGTH installed n)
message(STATUS "${n} installed files (${libraries} static libraries) free of ${SOURCE_DIR} and ${BINARY_DIR}")
file(REMOVE_RECURSE ${prefix})
