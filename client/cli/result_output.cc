#include "client/cli/result_output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "client/cli/wire_text.h"
#include "core/formats/csv.h"
#include "core/formats/result_json.h"
#include "core/formats/reward_model_json.h"
#include "core/continuous/knn_reward.h"
#include "proto/convert/job_state.h"
#include "proto/convert/result_document.h"
#include "proto/convert/stored_result.h"

namespace crirl::cli {

using convert::IsFinished;
constexpr auto StateName = convert::JobStateName;

std::string Mib(int64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", static_cast<double>(bytes) / (1 << 20));
  return buf;
}

// "[#######---------]  42%"
std::string Bar(double fraction) {
  constexpr int kWidth = 30;
  fraction = std::clamp(fraction, 0.0, 1.0);
  const int full = static_cast<int>(std::lround(fraction * kWidth));
  char pct[8];
  std::snprintf(pct, sizeof pct, "%3d%%", static_cast<int>(std::lround(fraction * 100)));
  return "[" + std::string(full, '#') + std::string(kWidth - full, '-') + "] " + pct;
}

// The result document of a fetched job (proto/convert/result_document.h).
absl::StatusOr<nlohmann::json> ResultJson(const std::string& job_id, const client::JobResult& r) {
  return convert::ResultDocumentJson(job_id, r.header, r.table);
}

absl::Status WriteText(const std::string& path, const std::string& text) {
  if (path == "-") {
    std::cout << text;
    return std::cout ? absl::OkStatus() : absl::InternalError("cannot write to stdout");
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) return absl::NotFoundError("cannot create " + path);
  out << text;
  out.close();
  if (!out) return absl::InternalError("cannot write " + path);
  return absl::OkStatus();
}

absl::Status WriteTable(const Matrix& table, const std::string& path) {
  if (table.size() == 0) {
    return absl::FailedPreconditionError("the job's result has no reward table (continuous domain)");
  }
  if (path == "-") return formats::WriteRewardTable(table, std::cout);
  return formats::WriteRewardTable(table, path);
}

void PrintJob(const v1::Job& job) {
  std::printf("job %s\n  state: %s", job.job_id().c_str(), StateName(job.state()).c_str());
  if (!job.phase().empty()) {
    std::printf(" (phase %s, %.0f%%)", job.phase().c_str(), 100.0 * job.progress());
  }
  if (job.cancel_requested() && !IsFinished(job.state())) std::printf(", cancel requested");
  std::printf("\n  dataset: %s\n  created: %s\n  started: %s\n  ended: %s\n  attempts: %d\n",
              job.spec().dataset_id().c_str(), TimestampText(job.create_time()).c_str(),
              TimestampText(job.start_time()).c_str(), TimestampText(job.end_time()).c_str(), job.attempts());
  if (!job.request_id().empty()) std::printf("  request id: %s\n", job.request_id().c_str());
  if (job.error().code() != 0) {
    std::printf("  error: %s: %s\n",
                absl::StatusCodeToString(static_cast<absl::StatusCode>(job.error().code())).c_str(),
                job.error().message().c_str());
  }
}

void PrintDiagnostics(const v1::ResultHeader& h, const Matrix& table) {
  const v1::Diagnostics& d = h.diagnostics();
  std::printf(
      "  |D| = %d pairs; ECO-Q: policy rank %d (bound %d), dimension %d; ECO-R: dimension %d\n",
      d.num_pairs(), d.policy_rank(), d.rank_bound(), d.eco_q_dimension(), d.eco_r_dimension());
  if (d.kept() + d.flipped() + d.dropped() > 0) {  // tr-heu's filter ran
    std::printf("  selection: kept %d, flipped %d, dropped %d\n", d.kept(), d.flipped(),
                d.dropped());
  }
  std::printf("  reward Hessian trace %.4g; first-order residual %.3g\n", d.hessian_trace(),
              d.first_order_residual());
  if (auto it = d.seconds().find("total"); it != d.seconds().end()) {
    std::printf("  solve time: %.3f s\n", it->second);
  }
  if (table.size() > 0) {
    std::printf("  reward table: %d x %d\n", static_cast<int>(table.rows()),
                static_cast<int>(table.cols()));
  }
  if (d.has_holdout()) {
    // The lines `crirl solve` prints for the same diagnostic (solve.cc).
    const v1::HeldoutDiagnostic& ho = d.holdout();
    const auto numbers = [](const google::protobuf::RepeatedField<double>& v) {
      std::string out = "[";
      for (int i = 0; i < v.size(); ++i) out += (i ? ", " : "") + absl::StrCat(v[i]);
      return out + "]";
    };
    std::printf("  held-out (%d folds): gradient %s in-sample %s; Hessian eigenvalues %s "
                "in-sample %s\n  verdict: %s\n",
                ho.folds(), numbers(ho.heldout_gradient()).c_str(),
                numbers(ho.in_sample_gradient()).c_str(),
                numbers(ho.heldout_hessian_eigenvalues()).c_str(),
                numbers(ho.in_sample_hessian_eigenvalues()).c_str(), ho.verdict().c_str());
  }
}


}  // namespace crirl::cli
