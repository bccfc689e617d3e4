add_executable(slidewave-bench slidewave_bench.cpp)
target_link_libraries(slidewave-bench PRIVATE slidewave_scenario)

add_executable(slidewave-server-bench server_bench.cpp)
target_link_libraries(slidewave-server-bench PRIVATE slidewave_grpc)
target_include_directories(slidewave-server-bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(slidewave-server-bench PRIVATE
  SLIDEWAVE_SERVER_BIN="$<TARGET_FILE:slidewave-server>")
add_dependencies(slidewave-server-bench slidewave-server)
