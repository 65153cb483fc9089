#include "core/steps/bootstrap.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"

namespace crirl {

absl::Status BootstrapOptions::Validate() const {
  if (replicates < 0 || replicates == 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "bootstrap.replicates: ", replicates, " must be 0 (off) or >= 2"));
  }
  if (!(level > 0.0 && level < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("bootstrap.level: ", level, " must be in (0, 1)"));
  }
  return absl::OkStatus();
}

namespace {

uint64_t SplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace

std::vector<int32_t> ResampleEpisodes(uint64_t seed, int32_t replicate, int32_t num_episodes) {
  // One stream per (seed, replicate): the replicate's start state is itself
  // a SplitMix64 output, so neighbouring seeds and replicates do not share
  // streams shifted by one.
  uint64_t mix = seed ^ (0xD1B54A32D192ED03ULL * (static_cast<uint64_t>(replicate) + 1));
  uint64_t state = SplitMix64(&mix);
  std::vector<int32_t> out(static_cast<size_t>(std::max(0, num_episodes)));
  if (num_episodes <= 0) return out;
  const uint64_t n = static_cast<uint64_t>(num_episodes);
  // Rejection keeps the draw uniform: accept below the largest multiple of n.
  const uint64_t limit = std::numeric_limits<uint64_t>::max() -
                         std::numeric_limits<uint64_t>::max() % n;
  for (int32_t& e : out) {
    uint64_t x;
    do {
      x = SplitMix64(&state);
    } while (x >= limit);
    e = static_cast<int32_t>(x % n);
  }
  return out;
}

bool PollReplicatesInside(const std::map<std::string, double>& seconds) {
  constexpr double kPolledReplicateSeconds = 0.1;
  double reward_seconds = 0.0;
  for (const char* phase : {"bc", "occupancy", "eco_q", "eco_r", "hessian", "select"}) {
    if (auto it = seconds.find(phase); it != seconds.end()) reward_seconds += it->second;
  }
  return reward_seconds >= kPolledReplicateSeconds;
}

double Quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const double h = (static_cast<double>(values.size()) - 1.0) * std::clamp(q, 0.0, 1.0);
  const size_t i = static_cast<size_t>(std::floor(h));
  if (i + 1 >= values.size()) return values.back();
  return values[i] + (h - static_cast<double>(i)) * (values[i + 1] - values[i]);
}

absl::StatusOr<BootstrapIntervals> RunBootstrap(const BootstrapOptions& options,
                                                int32_t num_episodes, ConstVectorRef full_reward,
                                                const ReplicateSolve& solve,
                                                const ProgressCallback& progress, double lo,
                                                double hi) {
  const auto start = std::chrono::steady_clock::now();
  if (auto st = options.Validate(); !st.ok()) return st;
  const int32_t num_replicates = options.replicates;
  const Eigen::Index num_points = full_reward.size();
  std::vector<std::optional<absl::StatusOr<Vector>>> slots(static_cast<size_t>(num_replicates));

  // Replicates may run concurrently: one lock serialises the caller's
  // callback, and the first stop (cancel, or a replicate's hard error)
  // makes every other replicate's polls ask to stop too.
  absl::Mutex mu;
  int32_t finished = 0;
  std::atomic<bool> stop{false};
  bool cancelled = false;
  auto poll = [&](const Progress& p, bool count) {
    if (stop.load()) return false;
    absl::MutexLock lock(&mu);
    if (count) ++finished;
    Progress mapped;
    mapped.phase = "bootstrap";
    mapped.fraction = lo + (hi - lo) * static_cast<double>(finished) / num_replicates;
    mapped.message = count ? absl::StrCat("replicate ", finished, "/", num_replicates)
                           : absl::StrCat("replicate ", finished + 1, "/", num_replicates,
                                          ": ", p.phase);
    if (progress && !progress(mapped)) {
      cancelled = true;
      stop.store(true);
      return false;
    }
    return true;
  };
  auto task = [&](int32_t b) {
    if (stop.load()) {
      slots[b] = absl::CancelledError("bootstrap stopped");
      return;
    }
    // Without a caller's callback the replicates get none either: nothing can
    // cancel them, and the solvers then run their uninterruptible library
    // calls inline instead of on a thread of their own
    // (core/base/abandonable_call.h), which costs copies of their inputs.
    const ProgressCallback inner =
        progress ? ProgressCallback([&poll](const Progress& p) { return poll(p, false); })
                 : ProgressCallback();
    absl::StatusOr<Vector> r =
        solve(b, ResampleEpisodes(options.seed, b, num_episodes), inner);
    const bool counts = r.ok() || absl::IsFailedPrecondition(r.status());
    if (!counts) stop.store(true);
    slots[b] = std::move(r);
    if (counts) poll({}, true);
  };
  if (options.executor) {
    options.executor(num_replicates, task);
  } else {
    for (int32_t b = 0; b < num_replicates; ++b) task(b);
  }
  if (cancelled) {
    return absl::CancelledError("cancelled during phase 'bootstrap'");
  }
  // A hard error of the lowest replicate (a cancel it saw because another
  // one failed is not the cause).
  for (const auto& slot : slots) {
    if (slot.has_value() && !slot->ok() && !absl::IsFailedPrecondition(slot->status()) &&
        !absl::IsCancelled(slot->status())) {
      return slot->status();
    }
  }
  for (const auto& slot : slots) {
    if (!slot.has_value() || (!slot->ok() && absl::IsCancelled(slot->status()))) {
      return absl::CancelledError("cancelled during phase 'bootstrap'");
    }
  }

  BootstrapIntervals out;
  out.replicates = num_replicates;
  out.level = options.level;
  out.seed = options.seed;
  std::vector<std::vector<double>> per_point(static_cast<size_t>(num_points));
  int32_t succeeded = 0;
  for (const auto& slot : slots) {
    if (!slot->ok()) {
      ++out.failed_replicates;
      continue;
    }
    const Vector& v = **slot;
    if (v.size() != num_points) {
      return absl::InternalError(absl::StrCat("bootstrap: a replicate's reward has ", v.size(),
                                              " points, expected ", num_points));
    }
    // Same norm as the full-data reward on the points this replicate visits.
    double full_sq = 0.0, rep_sq = 0.0;
    for (Eigen::Index i = 0; i < num_points; ++i) {
      if (std::isnan(v(i))) continue;
      full_sq += full_reward(i) * full_reward(i);
      rep_sq += v(i) * v(i);
    }
    if (!(rep_sq > 0.0) || !(full_sq > 0.0)) {
      ++out.failed_replicates;
      continue;
    }
    const double scale = std::sqrt(full_sq / rep_sq);
    for (Eigen::Index i = 0; i < num_points; ++i) {
      if (!std::isnan(v(i))) per_point[static_cast<size_t>(i)].push_back(scale * v(i));
    }
    ++succeeded;
  }
  if (succeeded < 2) {
    return absl::FailedPreconditionError(absl::StrCat(
        "bootstrap: ", succeeded, " of ", num_replicates,
        " replicates gave a reward (the others found no selectable reward); at least 2 must"));
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.lower = Vector::Constant(num_points, nan);
  out.upper = Vector::Constant(num_points, nan);
  out.visited = Vector::Zero(num_points);
  const double q_lo = (1.0 - options.level) / 2.0;
  const double q_hi = (1.0 + options.level) / 2.0;
  int64_t with_values = 0, stable = 0;
  for (Eigen::Index i = 0; i < num_points; ++i) {
    const std::vector<double>& values = per_point[static_cast<size_t>(i)];
    out.visited(i) = static_cast<double>(values.size()) / succeeded;
    if (values.empty()) continue;
    out.lower(i) = Quantile(values, q_lo);
    out.upper(i) = Quantile(values, q_hi);
    ++with_values;
    if (out.lower(i) > 0.0 || out.upper(i) < 0.0) ++stable;
  }
  out.stable_sign_fraction =
      with_values > 0 ? static_cast<double>(stable) / static_cast<double>(with_values) : 0.0;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace crirl
