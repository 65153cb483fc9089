#include "server/jobs/job_solve.h"

#include <exception>
#include <new>
#include <variant>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "core/base/thread_executor.h"
#include "core/continuous/continuous_crirl.h"
#include "core/crirl.h"
#include "proto/convert/dataset.h"
#include "proto/convert/stored_result.h"

namespace crirl::jobs {

absl::StatusOr<v1::store::StoredResult> SolveJob(const std::string& job_id,
                                                 const v1::store::DatasetContent& content,
                                                 const convert::JobOptions& options,
                                                 const ProgressCallback& progress,
                                                 int32_t bootstrap_threads) {
  try {
    if (const auto* given = std::get_if<ContinuousCrIrlOptions>(&options)) {
      ContinuousCrIrlOptions continuous = *given;
      continuous.bootstrap.executor = crirl::ThreadExecutor(bootstrap_threads);
      CRIRL_ASSIGN_OR_RETURN(ContinuousDataset dataset, convert::ToContinuousDataset(content));
      CRIRL_ASSIGN_OR_RETURN(ContinuousCrIrlResult result,
                             SolveContinuous(dataset, continuous, progress));
      return convert::ToStoredResult(job_id, result);
    }
    CrIrlOptions finite = std::get<CrIrlOptions>(options);
    finite.bootstrap.executor = crirl::ThreadExecutor(bootstrap_threads);
    CRIRL_ASSIGN_OR_RETURN(FiniteDataset dataset, convert::ToFiniteDataset(content));
    const Matrix features = convert::StateFeatures(content.header().finite());
    CRIRL_ASSIGN_OR_RETURN(CrIrlResult result,
                           SolveFinite(dataset, features.size() > 0 ? &features : nullptr,
                                       finite, progress));
    return convert::ToStoredResult(job_id, result);
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError("out of memory while running CR-IRL");
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("CR-IRL failed: ", e.what()));
  }
}

}  // namespace crirl::jobs
