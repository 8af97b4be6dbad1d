# C++ programs that use the core without Python: an example closed loop and the benchmark.
add_executable(closed_loop_example closed_loop_example.cpp)
target_link_libraries(closed_loop_example PRIVATE nlhinf::core)
