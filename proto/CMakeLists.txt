# crirl_proto: generated messages and gRPC stubs (in the build tree).
set(PROTO_SRC_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(PROTO_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${PROTO_GEN_DIR}/crirl/v1)
set(PROTO_FILES crirl/v1/crirl.proto crirl/v1/store.proto)
set(PROTO_SRCS)
foreach(proto ${PROTO_FILES})
  get_filename_component(base ${proto} NAME_WE)
  get_filename_component(dir ${proto} DIRECTORY)
  set(out_pb_cc ${PROTO_GEN_DIR}/${dir}/${base}.pb.cc)
  set(out_pb_h ${PROTO_GEN_DIR}/${dir}/${base}.pb.h)
  set(out_grpc_cc ${PROTO_GEN_DIR}/${dir}/${base}.grpc.pb.cc)
  set(out_grpc_h ${PROTO_GEN_DIR}/${dir}/${base}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${out_pb_cc} ${out_pb_h} ${out_grpc_cc} ${out_grpc_h}
    COMMAND protobuf::protoc
    ARGS -I${PROTO_SRC_DIR} -I/usr/include
         --cpp_out=${PROTO_GEN_DIR} --grpc_out=${PROTO_GEN_DIR}
         --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
         ${PROTO_SRC_DIR}/${proto}
    DEPENDS ${PROTO_SRC_DIR}/${proto} protobuf::protoc gRPC::grpc_cpp_plugin
    COMMENT "protoc ${proto}")
  list(APPEND PROTO_SRCS ${out_pb_cc} ${out_grpc_cc})
endforeach()
add_library(crirl_proto STATIC ${PROTO_SRCS})
target_include_directories(crirl_proto PUBLIC ${PROTO_GEN_DIR})
target_link_libraries(crirl_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_options(crirl_proto PRIVATE -w)

# crirl_convert: where protobuf messages meet core types, one file per
# concept (core never sees a message type).
add_library(crirl_convert STATIC
  convert/content_id.cc
  convert/dataset.cc
  convert/dataset_builder.cc
  convert/job_spec.cc
  convert/job_state.cc
  convert/string_map.cc
  convert/mapped_bytes.cc
  convert/result_document.cc
  convert/stored_result.cc
  convert/upload_chunks.cc)
target_include_directories(crirl_convert PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_convert PUBLIC crirl_proto crirl_core nlohmann_json::nlohmann_json
  PRIVATE crirl_formats OpenSSL::Crypto)
