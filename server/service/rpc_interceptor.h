// A server interceptor that gives unparseable requests of unary and
// server-streaming methods a proper answer: gRPC's sync server answers them
// INTERNAL with an empty message before any handler runs, so they were
// neither explained nor logged. This turns them into INVALID_ARGUMENT
// ("request: ...") and writes the one log line of the call. Streaming
// uploads parse their messages in the handler (crirl_service.cc).
#ifndef CRIRL_SERVER_SERVICE_RPC_INTERCEPTOR_H_
#define CRIRL_SERVER_SERVICE_RPC_INTERCEPTOR_H_

#include <memory>

#include <grpcpp/support/server_interceptor.h>

namespace crirl::service {

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MakeParseFailureInterceptorFactory();

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_RPC_INTERCEPTOR_H_
