# C harness of the C API (ase::c): built with a C compiler, in-tree (run by ctest) or
# against an installed package (cmake -S examples/c_api -DCMAKE_PREFIX_PATH=<prefix>).
cmake_minimum_required(VERSION 3.20)
project(ase_c_example LANGUAGES C)
if(NOT TARGET ase::c)
  find_package(ase 0.1 CONFIG REQUIRED)
endif()
add_executable(ase_c_example main.c)
set_target_properties(ase_c_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)
target_compile_options(ase_c_example PRIVATE
  $<$<C_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Werror>)
target_link_libraries(ase_c_example PRIVATE ase::c)
