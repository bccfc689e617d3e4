# Public API. slidewave_proto holds the messages (protobuf only, used by the
# runner); slidewave_grpc adds the service stubs for the server and clients.
set(SLIDEWAVE_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(SLIDEWAVE_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${SLIDEWAVE_PROTO_OUT}/slidewave/v1)
set(_scenario ${SLIDEWAVE_PROTO_DIR}/slidewave/v1/scenario.proto)
set(_service ${SLIDEWAVE_PROTO_DIR}/slidewave/v1/service.proto)
set(_gen ${SLIDEWAVE_PROTO_OUT}/slidewave/v1)

add_custom_command(
  OUTPUT ${_gen}/scenario.pb.cc ${_gen}/scenario.pb.h
  COMMAND protobuf::protoc --cpp_out=${SLIDEWAVE_PROTO_OUT} -I ${SLIDEWAVE_PROTO_DIR} ${_scenario}
  DEPENDS ${_scenario}
  COMMENT "protoc: scenario.proto")
add_library(slidewave_proto ${_gen}/scenario.pb.cc)
target_include_directories(slidewave_proto SYSTEM PUBLIC ${SLIDEWAVE_PROTO_OUT})
target_link_libraries(slidewave_proto PUBLIC protobuf::libprotobuf)
target_compile_options(slidewave_proto PRIVATE -w)  # generated code

add_custom_command(
  OUTPUT ${_gen}/service.pb.cc ${_gen}/service.pb.h ${_gen}/service.grpc.pb.cc ${_gen}/service.grpc.pb.h
  COMMAND protobuf::protoc --cpp_out=${SLIDEWAVE_PROTO_OUT} --grpc_out=${SLIDEWAVE_PROTO_OUT}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          -I ${SLIDEWAVE_PROTO_DIR} ${_service}
  DEPENDS ${_service} ${_scenario}
  COMMENT "protoc: service.proto")
# The service's messages alone (job events, summaries: protobuf only), for the
# runner's --events file; slidewave_grpc adds the stubs.
add_library(slidewave_messages ${_gen}/service.pb.cc)
target_link_libraries(slidewave_messages PUBLIC slidewave_proto)
target_compile_options(slidewave_messages PRIVATE -w)
add_library(slidewave_grpc ${_gen}/service.grpc.pb.cc)
target_link_libraries(slidewave_grpc PUBLIC slidewave_messages gRPC::grpc++)
target_compile_options(slidewave_grpc PRIVATE -w)

# Client stubs of the standard health and reflection services, for tests and tools.
set(_std_protos grpc/health/v1/health grpc/reflection/v1alpha/reflection)
set(_std_srcs)
foreach(stem ${_std_protos})
  get_filename_component(_dir ${SLIDEWAVE_PROTO_OUT}/${stem} DIRECTORY)
  file(MAKE_DIRECTORY ${_dir})
  add_custom_command(
    OUTPUT ${SLIDEWAVE_PROTO_OUT}/${stem}.pb.cc ${SLIDEWAVE_PROTO_OUT}/${stem}.grpc.pb.cc
    COMMAND protobuf::protoc --cpp_out=${SLIDEWAVE_PROTO_OUT} --grpc_out=${SLIDEWAVE_PROTO_OUT}
            --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
            -I ${SLIDEWAVE_PROTO_DIR} ${SLIDEWAVE_PROTO_DIR}/${stem}.proto
    DEPENDS ${SLIDEWAVE_PROTO_DIR}/${stem}.proto
    COMMENT "protoc: ${stem}.proto")
  list(APPEND _std_srcs ${SLIDEWAVE_PROTO_OUT}/${stem}.pb.cc ${SLIDEWAVE_PROTO_OUT}/${stem}.grpc.pb.cc)
endforeach()
add_library(slidewave_std_clients ${_std_srcs})
target_include_directories(slidewave_std_clients SYSTEM PUBLIC ${SLIDEWAVE_PROTO_OUT})
target_link_libraries(slidewave_std_clients PUBLIC gRPC::grpc++)
target_compile_options(slidewave_std_clients PRIVATE -w)
