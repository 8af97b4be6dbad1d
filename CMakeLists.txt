cmake_minimum_required(VERSION 3.18)
if(SKBUILD_PROJECT_NAME)
  project(${SKBUILD_PROJECT_NAME} VERSION ${SKBUILD_PROJECT_VERSION} LANGUAGES CXX)
else()
  # The version is written once, in pyproject.toml.
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml" _nlhinf_version_line REGEX "^version = ")
  string(REGEX REPLACE "^version = \"([0-9.]+)\".*" "\\1" _nlhinf_version "${_nlhinf_version_line}")
  project(nlhinf VERSION ${_nlhinf_version} LANGUAGES CXX)  # plain CMake: C++ tests, benchmarks, examples
endif()

# A project that adds nlhinf with add_subdirectory gets the library alone: tests, benchmarks and
# examples are built only when nlhinf is the top-level project.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR AND NOT SKBUILD_PROJECT_NAME)
  set(_nlhinf_top_level ON)
else()
  set(_nlhinf_top_level OFF)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Under scikit-build-core the extension is what we build; with plain CMake it is opt-in and lands
# in python/nlhinf/ so that a source checkout can be used in place (developers).
if(SKBUILD_PROJECT_NAME)
  set(_nlhinf_python_default ON)
else()
  set(_nlhinf_python_default OFF)
endif()
option(NLHINF_PYTHON "Build the Python extension nlhinf._core" ${_nlhinf_python_default})
option(NLHINF_BENCH "Build the C++ benchmarks and example programs" ${_nlhinf_top_level})
option(NLHINF_TESTS "Build the C++ tests (ctest, GoogleTest)" ${_nlhinf_top_level})
option(NLHINF_NATIVE "Optimise for this machine's CPU (-march=native); off for portable wheels" OFF)
option(NLHINF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NLHINF_WARNINGS_AS_ERRORS "Treat compiler warnings in nlhinf's own code as errors (scripts/test.sh turns it on)" OFF)
option(NLHINF_PINOCCHIO "Build the URDF part: arms from URDF files with Pinocchio (module nlhinf._urdf); see cmake/pinocchio.cmake" OFF)

find_package(Eigen3 3.4 QUIET CONFIG)
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR
    "nlhinf needs Eigen 3.4 (CMake package Eigen3, CONFIG mode) and did not find it.\n"
    "On Debian/Ubuntu install it with:  sudo apt-get install libeigen3-dev\n"
    "or point CMake at another copy with -DEigen3_DIR=/path/to/share/eigen3/cmake")
endif()

find_package(Threads REQUIRED)  # std::thread in batch.hpp (needed before glibc 2.34)

# The warnings every translation unit of ours is compiled with (the bindings, the C++ tests, the
# benchmarks; the core is header-only, so they cover it). Eigen's, pybind11's and Pinocchio's
# headers come through imported targets, as system headers: their warnings are not ours.
set(NLHINF_WARNINGS -Wall -Wextra)
if(NLHINF_WARNINGS_AS_ERRORS)
  list(APPEND NLHINF_WARNINGS -Werror)
endif()

# The header-only core, usable from any C++ program: target nlhinf::core.
add_library(nlhinf_core INTERFACE)
add_library(nlhinf::core ALIAS nlhinf_core)
target_include_directories(nlhinf_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/include)
target_link_libraries(nlhinf_core INTERFACE Eigen3::Eigen Threads::Threads)
target_compile_features(nlhinf_core INTERFACE cxx_std_17)
# Release flags (see bench/RESULTS.md): -O3 with Eigen's asserts off; no -ffast-math, so results
# stay IEEE-exact and the parity tests against numpy stay meaningful.
target_compile_options(nlhinf_core INTERFACE $<$<CONFIG:Release>:-O3>)
target_compile_definitions(nlhinf_core INTERFACE $<$<CONFIG:Release>:EIGEN_NO_DEBUG>)
if(NLHINF_NATIVE)
  target_compile_options(nlhinf_core INTERFACE -march=native)
endif()
if(NLHINF_SANITIZE)
  target_compile_options(nlhinf_core INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(nlhinf_core INTERFACE -fsanitize=address,undefined)
endif()

if(NLHINF_PYTHON)
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  python_add_library(_core MODULE cpp/src/module.cpp cpp/src/convert.cpp cpp/src/bind_models.cpp
                    cpp/src/bind_controllers.cpp cpp/src/bind_baselines.cpp cpp/src/bind_simulate.cpp WITH_SOABI)
  target_link_libraries(_core PRIVATE nlhinf::core pybind11::headers)
  target_compile_options(_core PRIVATE ${NLHINF_WARNINGS})
  if(SKBUILD_PROJECT_NAME)
    install(TARGETS _core DESTINATION nlhinf)
  else()
    set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python/nlhinf)
  endif()
endif()

if(NLHINF_PINOCCHIO)
  include(cmake/pinocchio.cmake)
endif()

if(NLHINF_BENCH)
  add_subdirectory(bench)
endif()

if(NLHINF_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
