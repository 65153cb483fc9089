// Calls with raw (unparsed) message bytes through grpc::GenericStub, for
// tests that send what no generated stub would: fuzzed payloads,
// unparseable requests. The caller sets up the context (deadline, metadata).
#ifndef CRIRL_TESTS_INTEGRATION_RAW_CALL_H_
#define CRIRL_TESTS_INTEGRATION_RAW_CALL_H_

#include <string>
#include <vector>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

namespace crirl::testing_support {

inline grpc::ByteBuffer ToBuffer(const std::string& bytes) {
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

// One unary call of `method` with `bytes` as the request; its status.
inline grpc::Status RawUnaryCall(grpc::GenericStub& stub, grpc::ClientContext* context,
                                 const std::string& method, const std::string& bytes) {
  grpc::ByteBuffer request = ToBuffer(bytes), response;
  grpc::CompletionQueue cq;
  auto call = stub.PrepareUnaryCall(context, method, request, &cq);
  call->StartCall();
  grpc::Status status;
  call->Finish(&response, &status, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  EXPECT_TRUE(cq.Next(&tag, &ok));
  return status;
}

// One streaming call of `method`: writes `messages` until the server
// refuses one, closes the writes, drains the responses (a server stream ends
// by itself) and returns the status.
inline grpc::Status RawStreamCall(grpc::GenericStub& stub, grpc::ClientContext* context,
                                  const std::string& method,
                                  const std::vector<std::string>& messages) {
  grpc::CompletionQueue cq;
  auto call = stub.PrepareCall(context, method, &cq);
  void* tag = nullptr;
  bool ok = false;
  call->StartCall(reinterpret_cast<void*>(1));
  cq.Next(&tag, &ok);
  for (const std::string& bytes : messages) {
    if (!ok) break;
    call->Write(ToBuffer(bytes), reinterpret_cast<void*>(2));
    cq.Next(&tag, &ok);
  }
  if (ok) {
    call->WritesDone(reinterpret_cast<void*>(3));
    cq.Next(&tag, &ok);
  }
  // The responses (if any) must be read before the status arrives.
  grpc::ByteBuffer response;
  while (true) {
    call->Read(&response, reinterpret_cast<void*>(4));
    if (!cq.Next(&tag, &ok) || !ok) break;
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  cq.Next(&tag, &ok);
  return status;
}

}  // namespace crirl::testing_support

#endif  // CRIRL_TESTS_INTEGRATION_RAW_CALL_H_
