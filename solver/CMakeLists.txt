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
  ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp
)
# slidewave::buildId() (core/build_info.hpp): regenerated at every build, the
# file rewritten only when the commit or the checkout's state changes.
add_custom_target(slidewave_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp
          -P ${CMAKE_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/build_info.cpp
  COMMENT "" VERBATIM)
add_dependencies(slidewave_solver slidewave_build_info)
target_include_directories(slidewave_solver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(slidewave_solver SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(slidewave_solver PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX ${HDF5_C_LIBRARIES})
target_compile_definitions(slidewave_solver PUBLIC ${HDF5_C_DEFINITIONS})
# errno is never read: without this g++ keeps a branch to libm's sqrt (for
# errno) after every square root in the pair loops.
target_compile_options(slidewave_solver PUBLIC -fno-math-errno)

# Under ThreadSanitizer the solver is left uninstrumented: its threads are OpenMP's, and
# Debian's libgomp is not built with TSan (every parallel region would look raced); the
# checked threads are the server's (tests/sanitizers/README.md). So it runs at speed.
if(SLIDEWAVE_SANITIZE MATCHES "thread")
  target_compile_options(slidewave_solver PRIVATE -fno-sanitize=thread)
endif()
