# pythonfmu's FMI wrapper (C++), linked against this machine's libpython so that hosts that are not
# Python (a C or C++ master, a compliance checker) can load the FMUs. The sources come from the
# pythonfmu source distribution (see pythonfmu_native.py); this file replaces its CMake files,
# which link no libpython (Python3::Module), so that the library names libpython as DT_NEEDED and
# finds it through its RUNPATH.
cmake_minimum_required(VERSION 3.18)
project(pythonfmu_export_embedded CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if (NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif ()

if (NOT PYTHONFMU_EXPORT_SRC)
  message(FATAL_ERROR "set PYTHONFMU_EXPORT_SRC to pythonfmu-export/src of the pythonfmu sources")
endif ()

# Python3_EXECUTABLE (the project's venv) decides which libpython: the one that interpreter runs on.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Embed)
message(STATUS "linking the FMU wrapper against ${Python3_LIBRARIES}")

add_library(pythonfmu-export SHARED
  ${PYTHONFMU_EXPORT_SRC}/pythonfmu/fmi2.cpp
  ${PYTHONFMU_EXPORT_SRC}/pythonfmu/PySlaveInstance.cpp)
target_include_directories(pythonfmu-export PRIVATE ${PYTHONFMU_EXPORT_SRC})
target_link_libraries(pythonfmu-export PRIVATE Python3::Python ${CMAKE_DL_LIBS})
# Fail at link time, not in a host, if any symbol is left undefined.
# -z nodelete: dlclose leaves the library mapped. The interpreter it started is never finalized
# (pythonfmu_native.py), so the code that started it stays too; glibc already keeps it because of
# libstdc++'s STB_GNU_UNIQUE symbols (std::regex), and this does not depend on that.
target_link_options(pythonfmu-export PRIVATE -Wl,--no-undefined -Wl,-z,nodelete)
set_target_properties(pythonfmu-export PROPERTIES
  BUILD_RPATH "${Python3_LIBRARY_DIRS}"
  SKIP_BUILD_RPATH OFF)
