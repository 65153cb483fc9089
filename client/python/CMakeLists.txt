# The `crirl` Python package in the build tree (build/client/python): the
# package sources plus gRPC stubs generated from the proto by protoc and
# Debian's grpc_python_plugin (protobuf-compiler-grpc). Use it with
# PYTHONPATH=build/client/python, or install with
# `pip install --no-build-isolation --no-deps client/python` (setup.py
# generates the same stubs).
find_program(CRIRL_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(NOT CRIRL_GRPC_PYTHON_PLUGIN)
  message(STATUS "grpc_python_plugin not found: the Python client package is not built")
  return()
endif()
set(PY_OUT ${CMAKE_CURRENT_BINARY_DIR})
set(PY_STUBS ${PY_OUT}/crirl/v1/crirl_pb2.py ${PY_OUT}/crirl/v1/crirl_pb2_grpc.py)
add_custom_command(
  OUTPUT ${PY_STUBS}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PY_OUT}/crirl/v1
  COMMAND protobuf::protoc -I${PROJECT_SOURCE_DIR}/proto -I/usr/include
          --python_out=${PY_OUT} --grpc_python_out=${PY_OUT}
          --plugin=protoc-gen-grpc_python=${CRIRL_GRPC_PYTHON_PLUGIN}
          ${PROJECT_SOURCE_DIR}/proto/crirl/v1/crirl.proto
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/crirl/v1/crirl.proto
  COMMENT "protoc (python) crirl/v1/crirl.proto")
set(PY_SOURCES crirl/__init__.py crirl/client.py crirl/errors.py crirl/messages.py crirl/reward_model.py
               crirl/wrappers.py crirl/v1/__init__.py
               crirl/formats/__init__.py crirl/formats/csv_dataset.py crirl/formats/csv_lexer.py
               crirl/formats/dataset.py crirl/formats/episode_arrays.py crirl/formats/features.py
               crirl/formats/hdf5_dataset.py crirl/formats/jsonl_dataset.py crirl/formats/npz_dataset.py)
# crirl.formats was one module before it became a package: a stale copy in an
# existing build tree would sit next to the package directory.
file(REMOVE ${PY_OUT}/crirl/formats.py)
set(PY_COPIES)
foreach(f ${PY_SOURCES})
  add_custom_command(
    OUTPUT ${PY_OUT}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${PY_OUT}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
  list(APPEND PY_COPIES ${PY_OUT}/${f})
endforeach()
add_custom_target(crirl_python ALL DEPENDS ${PY_STUBS} ${PY_COPIES})
