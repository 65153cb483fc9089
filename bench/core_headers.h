// The core headers of the benchmarks that have a *_before twin
// (bench/CMakeLists.txt): a twin is compiled against the baseline's
// headers, and a baseline from before core/ was grouped into folders
// (CRIRL_BASELINE_FLAT_CORE, set by CMake when the baseline has
// core/finite_mdp.h) has them at core/ itself.
#ifndef CRIRL_BENCH_CORE_HEADERS_H_
#define CRIRL_BENCH_CORE_HEADERS_H_

#ifdef CRIRL_BASELINE_FLAT_CORE
#include "core/continuous_crirl.h"
#include "core/continuous_dataset.h"
#include "core/crirl.h"
#include "core/expert_policy.h"
#include "core/finite_mdp.h"
#include "core/policy_hessian.h"
#else
#include "core/continuous/continuous_crirl.h"
#include "core/continuous/continuous_dataset.h"
#include "core/crirl.h"
#include "core/finite/finite_mdp.h"
#include "core/steps/expert_policy.h"
#include "core/steps/policy_hessian.h"
#endif
#include "core/envs/lqg.h"
#include "core/envs/taxi.h"
#include "core/envs/taxi_expert.h"

#endif  // CRIRL_BENCH_CORE_HEADERS_H_
