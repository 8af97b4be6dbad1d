# C++ tests of the header-only core, run by ctest (and under sanitizers with -DNLHINF_SANITIZE=ON).
add_executable(test_core test_core.cpp)
target_link_libraries(test_core PRIVATE nlhinf::core)
# Eigen's own malloc guard needs its asserts: keep them on in this test whatever the build type.
target_compile_definitions(test_core PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(test_core PRIVATE -UEIGEN_NO_DEBUG)
add_test(NAME test_core COMMAND test_core)

# The batch of nlhinf/batch.hpp (issue #5): bit-identity with single runs, per-run divergence, allocations.
find_package(Threads REQUIRED)
add_executable(test_batch test_batch.cpp)
target_link_libraries(test_batch PRIVATE nlhinf::core Threads::Threads)
add_test(NAME test_batch COMMAND test_batch)
