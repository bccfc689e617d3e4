# The scenario translation layer (API message -> solver case), shared by the
# server and the command-line runner; the runner; the server.
add_library(slidewave_scenario scenario/scenario.cpp)
target_include_directories(slidewave_scenario PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slidewave_scenario PUBLIC slidewave_solver slidewave_proto)

# Job events as the server logs them, shared by the runner's --events file.
add_library(slidewave_job_events jobs/job_events.cpp)
target_include_directories(slidewave_job_events PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slidewave_job_events PUBLIC slidewave_scenario slidewave_messages)

add_executable(slidewave-run cli/run_main.cpp cli/terminal_progress.cpp)
target_link_libraries(slidewave-run PRIVATE slidewave_job_events)

find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
add_library(slidewave_service jobs/store.cpp jobs/scheduler.cpp jobs/slurm.cpp api/service.cpp auth/tokens.cpp
  metrics/metrics.cpp)
target_include_directories(slidewave_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slidewave_service PUBLIC slidewave_job_events slidewave_grpc SQLite::SQLite3
  OpenSSL::Crypto prometheus-cpp::pull)

add_executable(slidewave-server main.cpp)
target_link_libraries(slidewave-server PRIVATE slidewave_service gRPC::grpc++_reflection)
