# The optional URDF part of nlhinf (-DNLHINF_PINOCCHIO=ON): arms from URDF files with
# Pinocchio's dynamics (cpp/include/nlhinf/arm/pinocchio.hpp) and the Python module nlhinf._urdf.
#
# Pinocchio comes from PyPI: `pip install pin cmeel-urdfdom[build]` puts libpinocchio, its CMake
# configuration and the urdfdom headers under the Python environment's cmeel.prefix, which is
# added to CMAKE_PREFIX_PATH here (from the Python interpreter CMake finds: the venv's, when its
# bin/ is first on PATH or Python_EXECUTABLE names it). Another Pinocchio (conda, ROS, a source
# build) is found through CMAKE_PREFIX_PATH or pinocchio_DIR as usual.
#
# Targets: nlhinf::pinocchio (the core plus Pinocchio, for C++ programs) and, with NLHINF_PYTHON,
# the module _urdf next to _core.
if(NLHINF_NATIVE)
  message(FATAL_ERROR "NLHINF_PINOCCHIO needs NLHINF_NATIVE=OFF: libpinocchio's Eigen objects are laid out for the "
                      "portable (16-byte) alignment, and code built with -march=native may assume 32 bytes.")
endif()
find_package(Python COMPONENTS Interpreter)
if(Python_Interpreter_FOUND)
  execute_process(COMMAND ${Python_EXECUTABLE} -c
                          "import sysconfig, os; p = os.path.join(sysconfig.get_paths()['platlib'], 'cmeel.prefix'); print(p if os.path.isdir(p) else '')"
                  OUTPUT_VARIABLE _nlhinf_cmeel_prefix OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(_nlhinf_cmeel_prefix)
    list(APPEND CMAKE_PREFIX_PATH "${_nlhinf_cmeel_prefix}")
  endif()
endif()
find_package(pinocchio CONFIG QUIET)
if(NOT pinocchio_FOUND)
  message(FATAL_ERROR
    "NLHINF_PINOCCHIO=ON needs Pinocchio (CMake package pinocchio) and did not find it.\n"
    "Install it into the Python environment CMake uses (${Python_EXECUTABLE}) with:\n"
    "    pip install pin \"cmeel-urdfdom[build]\"\n"
    "or point CMake at another copy with -Dpinocchio_DIR=/path/to/lib/cmake/pinocchio, "
    "or configure with -DNLHINF_PINOCCHIO=OFF (the built-in 2-DOF arm needs no Pinocchio).")
endif()
message(STATUS "nlhinf: URDF arms with Pinocchio ${pinocchio_VERSION} (${pinocchio_DIR})")

add_library(nlhinf_pinocchio INTERFACE)
add_library(nlhinf::pinocchio ALIAS nlhinf_pinocchio)
target_link_libraries(nlhinf_pinocchio INTERFACE nlhinf::core pinocchio::pinocchio_default pinocchio::pinocchio_parsers)

if(NLHINF_PYTHON)
  python_add_library(_urdf MODULE cpp/src/urdf/bind_urdf.cpp cpp/src/convert.cpp WITH_SOABI)
  target_include_directories(_urdf PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  target_link_libraries(_urdf PRIVATE nlhinf::pinocchio pybind11::headers)
  target_compile_options(_urdf PRIVATE ${NLHINF_WARNINGS})
  # Hidden symbols: this module's controller registry is its own, never _core's. libpinocchio is
  # found at run time next to the module's package, in site-packages/cmeel.prefix/lib (pip's
  # `pin`), or where the build found it.
  set_target_properties(_urdf PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  get_target_property(_nlhinf_pin_lib pinocchio::pinocchio_default IMPORTED_LOCATION_RELEASE)
  if(NOT _nlhinf_pin_lib)
    get_target_property(_nlhinf_pin_lib pinocchio::pinocchio_default LOCATION)
  endif()
  get_filename_component(_nlhinf_pin_libdir "${_nlhinf_pin_lib}" DIRECTORY)
  set_target_properties(_urdf PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib;${_nlhinf_pin_libdir}")
  if(SKBUILD_PROJECT_NAME)
    install(TARGETS _urdf DESTINATION nlhinf)
  else()
    set_target_properties(_urdf PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python/nlhinf)
  endif()
endif()
