include(GoogleTest)

# One GoogleTest executable per label; every test case is its own CTest test.
# Each test runs its solver on one OpenMP thread: ctest -j runs tests side by
# side, and two 2-thread solvers on 2 cores spin at every barrier (a 9 s test
# took over 3 min that way). Results do not depend on the thread count.
function(slidewave_test_suite name label timeout)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE slidewave_scenario GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SLIDEWAVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # The server tests' jobs run in the server's processes, with its own threads.
  set(env "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=passive")
  if(label STREQUAL "server")
    set(env "OMP_WAIT_POLICY=passive")
  endif()
  if(SLIDEWAVE_SANITIZE)  # tests/sanitizers/README.md
    list(APPEND env
      "ASAN_OPTIONS=fast_unwind_on_malloc=0:detect_stack_use_after_return=1"
      "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/sanitizers/lsan.supp"
      "UBSAN_OPTIONS=print_stacktrace=1"
      # TSan's reports go to files that scripts/tsan-reports sorts into ours and
      # those of the uninstrumented gRPC (exitcode=0: those alone fail no test).
      "TSAN_OPTIONS=log_path=${CMAKE_BINARY_DIR}/tsan-reports/tsan:exitcode=0:ignore_noninstrumented_modules=1:second_deadlock_stack=1")
    # Debian's libgomp is not built with TSan, whose every parallel region then
    # looks raced: under it the server's jobs run on one thread (the server takes
    # OMP_NUM_THREADS as its limit), and the threads checked are the server's own.
    if(SLIDEWAVE_SANITIZE MATCHES "thread" AND label STREQUAL "server")
      list(APPEND env "OMP_NUM_THREADS=1")
      file(MAKE_DIRECTORY "${CMAKE_BINARY_DIR}/tsan-reports")  # TSan does not make it
    endif()
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} TIMEOUT ${timeout}
    DISCOVERY_TIMEOUT 60)
  # The environment is set by a file CTest reads after the discovered tests: a list
  # given to gtest_discover_tests' PROPERTIES is split into property-value pairs on
  # the way (CMake 3.25), so that only its first variable was set (until 2026-12-24).
  set(env_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_environment.cmake")
  file(WRITE "${env_file}"
    "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES ENVIRONMENT \"${env}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${env_file}")
endfunction()

# Quick unit tests (seconds): label "unit".
slidewave_test_suite(solver_unit_tests unit 300
  solver/kernels_test.cpp
  solver/cell_grid_test.cpp
  solver/row_balance_test.cpp
  solver/wall_particles_test.cpp
  solver/terrain_guard_test.cpp
  solver/conservation_test.cpp
  solver/hdf5_test.cpp
  solver/restart_test.cpp
  solver/viscous_update_test.cpp
  solver/probes_test.cpp
  solver/stop_when_test.cpp
  solver/geometry_test.cpp
  solver/reservoir_test.cpp
  solver/rigid_body_test.cpp
  scenario/scenario_test.cpp
)

# The hot loop allocates nothing (a counting operator new for the whole
# executable, hence its own): label "unit".
slidewave_test_suite(solver_allocation_tests unit 300 solver/allocation_test.cpp)

# Physics validations against reference data (minutes): label "validation".
slidewave_test_suite(solver_validation_tests validation 1800
  solver/hydrostatic_test.cpp
  solver/dambreak_test.cpp
  solver/poiseuille_test.cpp
  solver/landslide_test.cpp
  solver/controlled_slip_test.cpp
  solver/pontesei_test.cpp
  solver/impulse_wave_test.cpp
  solver/solitary_wave_test.cpp
  solver/body_validation_test.cpp
)

# Integration tests against a real slidewave-server on 127.0.0.1: label "server".
slidewave_test_suite(server_integration_tests server 600 server/server_test.cpp
  server/store_test.cpp server/slurm_test.cpp server/slurm_job_test.cpp)
target_link_libraries(server_integration_tests PRIVATE slidewave_grpc slidewave_std_clients
  slidewave_service)
target_compile_definitions(server_integration_tests PRIVATE
  SLIDEWAVE_SERVER_BIN="$<TARGET_FILE:slidewave-server>"
  SLIDEWAVE_RUN_BIN="$<TARGET_FILE:slidewave-run>"
  SLIDEWAVE_FAKE_SLURM="${CMAKE_CURRENT_SOURCE_DIR}/server/fake-slurm")
add_dependencies(server_integration_tests slidewave-server slidewave-run)
