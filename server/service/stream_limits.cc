#include "server/service/stream_limits.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace crirl::service {

StreamLimits::Slot::~Slot() {
  if (limits_ != nullptr) limits_->Release(tenant_);
}

absl::StatusOr<StreamLimits::Slot> StreamLimits::Acquire(const std::string& tenant) {
  absl::MutexLock lock(&mu_);
  int32_t& n = in_use_[tenant];
  if (cap_ > 0 && n >= cap_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("this tenant already has ", n, " ", what_, " (the server's limit, ", flag_,
                     " = ", cap_, "); end one, or retry later"));
  }
  ++n;
  return Slot(this, tenant);
}

int32_t StreamLimits::InUse(const std::string& tenant) const {
  absl::MutexLock lock(&mu_);
  const auto it = in_use_.find(tenant);
  return it == in_use_.end() ? 0 : it->second;
}

void StreamLimits::Release(const std::string& tenant) {
  absl::MutexLock lock(&mu_);
  auto it = in_use_.find(tenant);
  if (it != in_use_.end() && --it->second <= 0) in_use_.erase(it);
}

}  // namespace crirl::service
