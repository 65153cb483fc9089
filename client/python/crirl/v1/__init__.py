# Generated gRPC stubs (crirl_pb2.py, crirl_pb2_grpc.py) are placed here by
# the build (CMake: build/client/python; pip: setup.py).
