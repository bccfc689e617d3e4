# The solver library: physics, case building, probes and the HDF5 result.
# No gRPC or protobuf here.
add_library(slidewave_solver
  core/particles.cpp
  neighbours/cell_grid.cpp
  boundaries/box.cpp
  boundaries/terrain_guard.cpp
  bodies/rigid_bodies.cpp
  build/geometry.cpp
  build/case_builder.cpp
  build/reservoir.cpp
  probes/probes.cpp
  time/simulation.cpp
  io/h5.cpp
  io/result_file.cpp
)
target_include_directories(slidewave_solver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(slidewave_solver SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(slidewave_solver PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX ${HDF5_C_LIBRARIES})
target_compile_definitions(slidewave_solver PUBLIC ${HDF5_C_DEFINITIONS})
# errno is never read: without this g++ keeps a branch to libm's sqrt (for
# errno) after every square root in the pair loops.
target_compile_options(slidewave_solver PUBLIC -fno-math-errno)
