# Minimal outside consumer of the installed C++ engine (no Python involved).
cmake_minimum_required(VERSION 3.20)
project(ase_consumer LANGUAGES CXX)
find_package(ase 0.1 CONFIG REQUIRED)
add_executable(ase_consumer main.cpp)
target_link_libraries(ase_consumer PRIVATE ase::core ase::sim)
# The bundled aero tables of that installation (compressible models need them): pass
# ase_DATA_DIR as the ASE_DATA_DIR environment variable, or ase_AERO_DATA_DIR as
# AeroOptions::data_dir; an executable installed into the same prefix's bin/ needs neither.
message(STATUS "ase ${ase_VERSION}: data in ${ase_DATA_DIR}")
