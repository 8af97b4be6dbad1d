# C++ programs that use the core without Python: an example closed loop, the benchmark
# (bench_core, see bench/RESULTS.md) and the 1 kHz real-time loop example.
find_package(Threads REQUIRED)

add_executable(closed_loop_example closed_loop_example.cpp)
target_link_libraries(closed_loop_example PRIVATE nlhinf::core)

add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE nlhinf::core Threads::Threads)

add_executable(realtime_loop realtime_loop.cpp)
target_link_libraries(realtime_loop PRIVATE nlhinf::core)
