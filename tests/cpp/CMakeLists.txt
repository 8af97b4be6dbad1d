# C++ tests of the header-only core on GoogleTest, run by ctest (and under sanitizers with
# -DNLHINF_SANITIZE=ON). They use the core without Python.
find_package(GTest CONFIG QUIET)
if(NOT GTest_FOUND)
  find_package(GTest QUIET)
endif()
if(NOT GTest_FOUND)
  message(FATAL_ERROR "The C++ tests need GoogleTest: sudo apt-get install libgtest-dev "
                      "(or configure with -DNLHINF_TESTS=OFF)")
endif()
find_package(Threads REQUIRED)
include(GoogleTest)

foreach(name test_models test_controllers test_simulation test_weighted_hinf test_baselines)
  add_executable(${name} ${name}.cpp allocation_counter.cpp)
  target_link_libraries(${name} PRIVATE nlhinf::core GTest::gtest GTest::gtest_main Threads::Threads)
  # Eigen's own malloc guard needs its asserts: keep them on in the tests whatever the build type.
  target_compile_definitions(${name} PRIVATE EIGEN_RUNTIME_NO_MALLOC)
  target_compile_options(${name} PRIVATE -UEIGEN_NO_DEBUG ${NLHINF_WARNINGS})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST)
endforeach()

# The URDF arm (Pinocchio), with -DNLHINF_PINOCCHIO=ON: allocation checks of its plant, controller
# and closed-loop steps (cmake/pinocchio.cmake finds Pinocchio; the UR5 comes from example-robot-data).
if(NLHINF_PINOCCHIO)
  add_executable(test_urdf test_urdf.cpp allocation_counter.cpp)
  target_link_libraries(test_urdf PRIVATE nlhinf::pinocchio GTest::gtest GTest::gtest_main Threads::Threads)
  set(_nlhinf_ur5 "${_nlhinf_cmeel_prefix}/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
  if(NOT EXISTS "${_nlhinf_ur5}")
    set(_nlhinf_ur5 "")
  endif()
  target_compile_definitions(test_urdf PRIVATE NLHINF_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
                                               NLHINF_UR5_URDF="${_nlhinf_ur5}")
  target_compile_options(test_urdf PRIVATE ${NLHINF_WARNINGS})
  gtest_discover_tests(test_urdf DISCOVERY_MODE PRE_TEST)
endif()
