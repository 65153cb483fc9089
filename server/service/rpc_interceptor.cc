#include "server/service/rpc_interceptor.h"

#include <string>

#include "server/jobs/safe_log.h"
#include "server/service/rpc_log.h"

namespace crirl::service {
namespace {

using grpc::experimental::InterceptionHookPoints;

class ParseFailureInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit ParseFailureInterceptor(grpc::experimental::ServerRpcInfo* info)
      : method_(info->method() == nullptr ? "" : info->method()),
        one_request_(info->type() == grpc::experimental::ServerRpcInfo::Type::UNARY ||
                     info->type() == grpc::experimental::ServerRpcInfo::Type::SERVER_STREAMING),
        log_(jobs::SafeForLog(method_.substr(method_.rfind('/') + 1), 64), nullptr) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (one_request_ &&
        methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE) &&
        methods->GetRecvMessage() == nullptr) {
      parse_failed_ = true;
    }
    if (parse_failed_ &&
        methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const std::string short_name = method_.substr(method_.rfind('/') + 1);
      const std::string message =
          "request: not a valid " + short_name +
          " request message (cannot parse the payload); nothing was done";
      methods->ModifySendStatus(log_.Finish(absl::InvalidArgumentError(message)));
    }
    methods->Proceed();
  }

 private:
  const std::string method_;
  const bool one_request_;
  RpcLog log_;  // its timer starts with the call
  bool parse_failed_ = false;
};

class Factory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    return new ParseFailureInterceptor(info);
  }
};

}  // namespace

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MakeParseFailureInterceptorFactory() {
  return std::make_unique<Factory>();
}

}  // namespace crirl::service
