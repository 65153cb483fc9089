// The default spdlog logger's lines while a CapturedLog lives (a ring of the
// last 1000), for tests that assert what the server logs; the previous
// logger comes back when it is destroyed.
#ifndef CRIRL_TESTS_SUPPORT_CAPTURED_LOG_H_
#define CRIRL_TESTS_SUPPORT_CAPTURED_LOG_H_

#include <memory>
#include <string>
#include <vector>

#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

namespace crirl::testutil {

class CapturedLog {
 public:
  CapturedLog()
      : previous_(spdlog::default_logger()),
        sink_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(1000)) {
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("captured", sink_));
  }
  ~CapturedLog() { spdlog::set_default_logger(previous_); }
  CapturedLog(const CapturedLog&) = delete;
  CapturedLog& operator=(const CapturedLog&) = delete;

  // The lines that mention `needle`.
  std::vector<std::string> Lines(const std::string& needle) const {
    std::vector<std::string> out;
    for (const std::string& line : sink_->last_formatted()) {
      if (line.find(needle) != std::string::npos) out.push_back(line);
    }
    return out;
  }

 private:
  std::shared_ptr<spdlog::logger> previous_;
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
};

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_CAPTURED_LOG_H_
