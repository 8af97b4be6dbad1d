# C++ programs that use the core without Python: an example closed loop, the benchmark
# (bench_core, see bench/RESULTS.md) and the 1 kHz real-time loop example.
find_package(Threads REQUIRED)

add_executable(closed_loop_example closed_loop_example.cpp)
target_link_libraries(closed_loop_example PRIVATE nlhinf::core)

add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE nlhinf::core Threads::Threads)

add_executable(realtime_loop realtime_loop.cpp)
target_link_libraries(realtime_loop PRIVATE nlhinf::core)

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
