"""Builds the crirl package, generating the gRPC stubs (crirl/v1/crirl_pb2*.py)
from proto/crirl/v1/crirl.proto with protoc and Debian's grpc_python_plugin
(package protobuf-compiler-grpc), so that

    pip install --no-build-isolation --no-deps client/python

works offline. Environment: CRIRL_PROTO_DIR (default ../../proto),
PROTOC (protoc), GRPC_PYTHON_PLUGIN (/usr/bin/grpc_python_plugin).
"""
import os
import shutil
import subprocess

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))


def generate_stubs(out_dir):
    proto_dir = os.environ.get("CRIRL_PROTO_DIR", os.path.join(HERE, "..", "..", "proto"))
    protoc = os.environ.get("PROTOC") or shutil.which("protoc") or "protoc"
    plugin = os.environ.get("GRPC_PYTHON_PLUGIN") or shutil.which("grpc_python_plugin") \
        or "/usr/bin/grpc_python_plugin"
    os.makedirs(os.path.join(out_dir, "crirl", "v1"), exist_ok=True)
    subprocess.check_call([protoc, f"-I{proto_dir}", "-I/usr/include", f"--python_out={out_dir}",
                           f"--grpc_python_out={out_dir}", f"--plugin=protoc-gen-grpc_python={plugin}",
                           os.path.join(proto_dir, "crirl", "v1", "crirl.proto")])
    open(os.path.join(out_dir, "crirl", "v1", "__init__.py"), "a").close()


class BuildWithStubs(build_py):
    def run(self):
        super().run()
        if not os.path.exists(os.path.join(self.build_lib, "crirl", "v1", "crirl_pb2_grpc.py")):
            generate_stubs(self.build_lib)


setup(cmdclass={"build_py": BuildWithStubs})
