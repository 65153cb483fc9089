#include "server/service/log_format.h"

#include <cstdio>
#include <cstring>
#include <memory>

#include <google/protobuf/stubs/logging.h>
#include <grpc/support/log.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "server/jobs/safe_log.h"

namespace crirl::service {
namespace {

class JsonMessageFlag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    const std::string escaped = JsonEscape(std::string(msg.payload.data(), msg.payload.size()));
    dest.append(escaped.data(), escaped.data() + escaped.size());
  }
  std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<JsonMessageFlag>();
  }
};

// The two libraries that print on stderr by themselves (libprotobuf: a
// client's string field with invalid UTF-8; gRPC core: a failed TLS
// handshake, say) go through the default logger instead, so that with
// --log-format json every line on stderr is one JSON object.
const char* Basename(const char* path) {
  const char* slash = path != nullptr ? std::strrchr(path, '/') : nullptr;
  return slash != nullptr ? slash + 1 : (path != nullptr ? path : "?");
}

void ProtobufLog(google::protobuf::LogLevel level, const char* filename, int line,
                 const std::string& message) {
  spdlog::level::level_enum l = spdlog::level::info;
  switch (level) {
    case google::protobuf::LOGLEVEL_INFO: l = spdlog::level::info; break;
    case google::protobuf::LOGLEVEL_WARNING: l = spdlog::level::warn; break;
    case google::protobuf::LOGLEVEL_ERROR: l = spdlog::level::err; break;
    case google::protobuf::LOGLEVEL_FATAL: l = spdlog::level::critical; break;
  }
  spdlog::default_logger_raw()->log(l, "libprotobuf {}:{}: {}", Basename(filename), line,
                                    jobs::SafeForLog(message, 2048));
}

void GrpcLog(gpr_log_func_args* args) {
  spdlog::level::level_enum l = spdlog::level::err;
  if (args->severity == GPR_LOG_SEVERITY_DEBUG) l = spdlog::level::debug;
  if (args->severity == GPR_LOG_SEVERITY_INFO) l = spdlog::level::info;
  spdlog::default_logger_raw()->log(l, "grpc {}:{}: {}", Basename(args->file), args->line,
                                    jobs::SafeForLog(args->message != nullptr ? args->message : "",
                                                     2048));
}

}  // namespace

void RouteLibraryLogs() {
  google::protobuf::SetLogHandler(&ProtobufLog);
  gpr_set_log_function(&GrpcLog);
}

std::string JsonEscape(const std::string& s) {
  std::string out;
  out.reserve(s.size() + 8);
  jobs::AppendEscaped(s, &out, [](unsigned char u, std::string* dest) {
    if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", u);
      *dest += buf;
    } else {
      dest->push_back(static_cast<char>(u));
    }
  });
  return out;
}

absl::Status ConfigureLogging(const std::string& name, const std::string& format) {
  if (format != "text" && format != "json") {
    return absl::InvalidArgumentError("--log-format: \"" + format + "\" is not text or json");
  }
  auto logger = spdlog::stderr_color_mt(name);
  if (format == "json") {
    auto formatter = std::make_unique<spdlog::pattern_formatter>(spdlog::pattern_time_type::utc);
    formatter->add_flag<JsonMessageFlag>('*').set_pattern(
        R"({"time":"%Y-%m-%dT%H:%M:%S.%fZ","level":"%l","logger":"%n","msg":"%*"})");
    logger->set_formatter(std::move(formatter));
  }
  spdlog::set_default_logger(logger);
  RouteLibraryLogs();
  return absl::OkStatus();
}

}  // namespace crirl::service
