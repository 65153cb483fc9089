// Per-tenant caps on the long-lived calls (open WatchJob streams, uploads in
// progress): each holds a gRPC thread for as long as it lasts, so one tenant
// opening hundreds of them could starve every other tenant (600 streams were
// 617 server threads). A call takes a slot for its tenant before it starts
// and gives it back when it ends; past the cap it is RESOURCE_EXHAUSTED.
#ifndef CRIRL_SERVER_SERVICE_STREAM_LIMITS_H_
#define CRIRL_SERVER_SERVICE_STREAM_LIMITS_H_

#include <cstdint>
#include <map>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"

namespace crirl::service {

class StreamLimits {
 public:
  // A held slot; gives it back when destroyed.
  class Slot {
   public:
    Slot(Slot&& other) noexcept : limits_(other.limits_), tenant_(std::move(other.tenant_)) {
      other.limits_ = nullptr;
    }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;
    Slot& operator=(Slot&&) = delete;
    ~Slot();

   private:
    friend class StreamLimits;
    Slot(StreamLimits* limits, std::string tenant) : limits_(limits), tenant_(std::move(tenant)) {}
    StreamLimits* limits_;
    std::string tenant_;
  };

  // `what` names the calls in messages ("open WatchJob streams"), `flag` the
  // server flag that sets the cap; cap <= 0 means no cap.
  StreamLimits(std::string what, std::string flag, int32_t cap)
      : what_(std::move(what)), flag_(std::move(flag)), cap_(cap) {}

  // A slot for `tenant`, or RESOURCE_EXHAUSTED naming the cap and the flag.
  absl::StatusOr<Slot> Acquire(const std::string& tenant);
  // How many slots `tenant` holds now.
  int32_t InUse(const std::string& tenant) const;

 private:
  void Release(const std::string& tenant);

  const std::string what_;
  const std::string flag_;
  const int32_t cap_;
  mutable absl::Mutex mu_;
  std::map<std::string, int32_t> in_use_ ABSL_GUARDED_BY(mu_);
};

}  // namespace crirl::service

#endif  // CRIRL_SERVER_SERVICE_STREAM_LIMITS_H_
