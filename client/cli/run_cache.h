// The experiment run cache of `crirl experiment` (eval::RunCache): one JSON
// file per unit of work under a directory, so an interrupted full-count
// experiment resumes with --resume. File runs/<fnv1a-64 of key>.json holds
// {"key": ..., "result": EvaluationResult}; a file whose key differs (a
// hash collision) or that does not parse is ignored and recomputed. Doubles
// are written so that they read back bit for bit (nlohmann's round-trip
// formatting); non-finite values as null (read back as NaN).
#ifndef CRIRL_CLIENT_CLI_RUN_CACHE_H_
#define CRIRL_CLIENT_CLI_RUN_CACHE_H_

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/eval/evaluate.h"
#include "core/experiments/experiments.h"

namespace crirl::cli {

nlohmann::json EvaluationResultToJson(const eval::EvaluationResult& r);
// InvalidArgument naming the field when `j` is not such a document.
absl::StatusOr<eval::EvaluationResult> EvaluationResultFromJson(const nlohmann::json& j);

class DirectoryRunCache : public eval::RunCache {
 public:
  // Stores always; loads only when `reuse` (crirl experiment --resume).
  DirectoryRunCache(std::string dir, bool reuse) : dir_(std::move(dir)), reuse_(reuse) {}
  std::optional<eval::EvaluationResult> Load(const std::string& key) override;
  absl::Status Store(const std::string& key, const eval::EvaluationResult& result) override;
  int64_t reused() const { return reused_; }
  int64_t stored() const { return stored_; }

 private:
  std::string PathOf(const std::string& key) const;
  std::string dir_;
  bool reuse_;
  int64_t reused_ = 0, stored_ = 0;
};

}  // namespace crirl::cli

#endif  // CRIRL_CLIENT_CLI_RUN_CACHE_H_
