# C++ programs that use the core without Python: the micro-benchmarks (bench_core, on Google
# Benchmark; see bench/RESULTS.md), an example closed loop and the 1 kHz real-time loop example.
find_package(Threads REQUIRED)
find_package(benchmark CONFIG QUIET)
if(NOT benchmark_FOUND)
  message(FATAL_ERROR
    "The C++ benchmarks (bench/) need Google Benchmark (CMake package 'benchmark') and did not find it.\n"
    "On Debian/Ubuntu install it with:  sudo apt-get install libbenchmark-dev\n"
    "or point CMake at another copy with -Dbenchmark_DIR=/path/to/lib/cmake/benchmark,\n"
    "or configure without the benchmarks and examples: -DNLHINF_BENCH=OFF")
endif()

# The heap-allocation counter of the C++ tests (it replaces the global operator new of the
# program it is linked into); bench_core reports allocations per iteration with it.
set(_nlhinf_allocation_counter_dir ${PROJECT_SOURCE_DIR}/tests/cpp)

add_executable(bench_core bench_core.cpp ${_nlhinf_allocation_counter_dir}/allocation_counter.cpp)
target_include_directories(bench_core PRIVATE ${_nlhinf_allocation_counter_dir})
target_link_libraries(bench_core PRIVATE nlhinf::core benchmark::benchmark Threads::Threads)

add_executable(closed_loop_example closed_loop_example.cpp)
target_link_libraries(closed_loop_example PRIVATE nlhinf::core)

add_executable(realtime_loop realtime_loop.cpp)
target_link_libraries(realtime_loop PRIVATE nlhinf::core)

foreach(_target bench_core closed_loop_example realtime_loop)
  target_compile_options(${_target} PRIVATE ${NLHINF_WARNINGS})
endforeach()

# The URDF arm's closed-loop step next to Pinocchio's aba (-DNLHINF_PINOCCHIO=ON), and its 1 kHz
# loop (bench_urdf --realtime): one program, as each Pinocchio translation unit is slow to compile.
if(NLHINF_PINOCCHIO)
  set(_nlhinf_ur5 "${_nlhinf_cmeel_prefix}/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
  if(NOT EXISTS "${_nlhinf_ur5}")
    set(_nlhinf_ur5 "")
  endif()
  add_executable(bench_urdf bench_urdf.cpp)
  target_link_libraries(bench_urdf PRIVATE nlhinf::pinocchio)
  target_compile_definitions(bench_urdf PRIVATE NLHINF_UR5_URDF="${_nlhinf_ur5}")
endif()
