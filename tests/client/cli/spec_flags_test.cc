// client/cli/spec_flags: every solver flag means the same thing in process
// (`crirl solve`: ResolveSpecFlags) and on a server (`submit`/`run`: the
// spec serialized, parsed by the server and converted there), and each flag
// reaches the option it names with the value given.
#include "client/cli/spec_flags.h"

#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <variant>
#include <vector>

#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/convert/job_spec.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace crirl::cli {
namespace {

using ::crirl::testutil::ContinuousHeader;
using ::crirl::testutil::FiniteHeader;
using ::testing::HasSubstr;

std::string Num(double v) { return absl::StrFormat("%.17g", v); }
std::string Nums(const Eigen::Ref<const Matrix>& m) {
  std::vector<std::string> parts;
  for (Eigen::Index i = 0; i < m.size(); ++i) parts.push_back(Num(m.data()[i]));
  return absl::StrJoin(parts, ",");
}

// Every option a flag sets, as text, so that two resolutions compare whole.
std::string Describe(const convert::JobOptions& options) {
  if (const auto* o = std::get_if<CrIrlOptions>(&options)) {
    return absl::StrCat(
        "eps=", Num(o->eps), " theta=", o->theta ? Nums(*o->theta) : "-", " l2=", Num(o->bc.l2),
        " occupancy=", std::string(OccupancyEstimatorName(o->occupancy)), " eco_q=",
        Num(o->eco_q.relative_tolerance), " eco_r=", std::string(EcoRModeName(o->eco_r.mode)), "/",
        Num(o->eco_r.relative_tolerance), " criterion=", std::string(CriterionName(o->selection.criterion)),
        " ratio=", Num(o->selection.definiteness_ratio), " sdp=", Num(o->selection.sdp.epsilon),
        " penalty=",
        o->completion.unvisited_penalty ? Num(*o->completion.unvisited_penalty) : "-",
        " absorbing=", o->completion.absorbing_state, " solver=", std::string(SolverPathName(o->solver)),
        " bootstrap=", o->bootstrap.replicates, "/", Num(o->bootstrap.level), "/", o->bootstrap.seed);
  }
  const auto& o = std::get<ContinuousCrIrlOptions>(options);
  return absl::StrCat(
      "policy=", std::string(ContinuousPolicyModelName(o.policy)), " covariance=", Nums(o.covariance),
      " gain=", o.gain == GainStructure::kDiagonal ? "diagonal" : "full",
      " rbf=", o.rbf.centres_per_dim, "/", Num(o.rbf.width), "/", o.rbf.bias,
      " theta=", o.theta ? Nums(*o.theta) : "-", " ridge=", Num(o.bc_ridge),
      " eco_q=", Num(o.eco_q.relative_tolerance), " eco_r=", std::string(EcoRModeName(o.eco_r.mode)), "/",
      Num(o.eco_r.relative_tolerance), " value=", std::string(ValueEstimatorName(o.value_estimator)), "/",
      o.value_neighbors, "/", Num(o.value_bandwidth), "/",
      std::string(ValueBandwidthRuleName(o.value_bandwidth_rule)),
      " criterion=", std::string(CriterionName(o.selection.criterion)),
      " ratio=", Num(o.selection.definiteness_ratio), " sdp=", Num(o.selection.sdp.epsilon),
      " knn=", o.knn.num_neighbors, "/", Num(o.knn.state_bandwidth), "/",
      Num(o.knn.action_bandwidth), " penalty=", o.knn.penalty.enabled, "/",
      Num(o.knn.penalty.alpha), "/", o.knn.penalty.num_neighbors, "/",
      Num(o.knn.penalty.bandwidth), " solver=", std::string(SolverPathName(o.solver)),
      " max_samples=", o.max_samples, " absorbing=",
      std::string(AbsorbingRuleName(o.absorbing.rule)), "/", Num(o.absorbing.margin),
      " generalize=", std::string(GeneralizationName(o.generalize.method)), "/",
      o.generalize.basis_size, " holdout=", o.holdout.folds, " bootstrap=", o.bootstrap.replicates,
      "/", Num(o.bootstrap.level), "/", o.bootstrap.seed);
}

// The flags parsed as a command line would give them.
struct Parsed {
  CLI::App app{"spec flags"};
  SpecFlags flags;
  explicit Parsed(const std::string& args) {
    AddSpecFlags(&app, &flags);
    app.parse(args, /*program_name_included=*/false);
  }
};

// `crirl solve`'s resolution.
absl::StatusOr<convert::JobOptions> InProcess(const std::string& args,
                                              const v1::DatasetHeader& header) {
  Parsed p(args);
  return ResolveSpecFlags(p.flags, header);
}

// `submit`/`run`: the spec over the wire (bytes), then the server's conversion
// on the header it stored.
absl::StatusOr<convert::JobOptions> Remote(const std::string& args,
                                           const v1::DatasetHeader& header) {
  Parsed p(args);
  absl::StatusOr<v1::JobSpec> spec = BuildSpec(p.flags, header);
  if (!spec.ok()) return spec.status();
  v1::JobSpec received;
  v1::DatasetHeader stored;
  EXPECT_TRUE(received.ParseFromString(spec->SerializeAsString()));
  EXPECT_TRUE(stored.ParseFromString(header.SerializeAsString()));
  return convert::ToJobOptions(received, stored);
}

struct FlagCase {
  std::string args;
  bool continuous;
  // The option the flag sets, with the value given.
  std::function<void(const convert::JobOptions&)> check;
};

const CrIrlOptions& F(const convert::JobOptions& o) { return std::get<CrIrlOptions>(o); }
const ContinuousCrIrlOptions& C(const convert::JobOptions& o) {
  return std::get<ContinuousCrIrlOptions>(o);
}

// In a directory of this process: a shared name under the test temp dir was
// rewritten by another run of this test on the same machine (read back as
// "no data rows").
std::string ThetaFile(const std::vector<double>& values) {
  const std::string path = testutil::ProcessTempFile(absl::StrCat("theta_", values.size(), ".csv"));
  std::ofstream out(path);
  for (double v : values) out << v << "\n";
  return path;
}

// A flag of an option that both domains' options have under the same name:
// one case on finite data and one on continuous data, with the same check.
template <typename Check>
std::vector<FlagCase> BothDomains(const std::string& args, Check check) {
  return {{args, false, [check](const convert::JobOptions& o) { check(F(o)); }},
          {args, true, [check](const convert::JobOptions& o) { check(C(o)); }}};
}

std::vector<FlagCase> Cases() {
  const std::string theta4 = ThetaFile({0.5, -1, 2, 0.25});  // finite: 2 actions x 2 states
  const std::string theta1 = ThetaFile({-0.75});             // continuous 1 x 1 gain
  std::vector<FlagCase> cases = {
      // Finite data (2 states, 2 actions, one-hot features).
      {"--eps 0.2", false, [](auto& o) { EXPECT_EQ(F(o).eps, 0.2); }},
      {"--l2 0.003", false, [](auto& o) { EXPECT_EQ(F(o).bc.l2, 0.003); }},
      {"--l2 0", false, [](auto& o) { EXPECT_EQ(F(o).bc.l2, 0.0); }},
      {"--occupancy monte-carlo", false,
       [](auto& o) { EXPECT_EQ(F(o).occupancy, OccupancyEstimator::kMonteCarlo); }},
      {"--unvisited-penalty -3", false,
       [](auto& o) { EXPECT_EQ(F(o).completion.unvisited_penalty, -3.0); }},
      {"--unvisited-penalty 0", false,
       [](auto& o) { EXPECT_EQ(F(o).completion.unvisited_penalty, 0.0); }},
      {"--theta " + theta4, false, [](auto& o) { EXPECT_EQ(F(o).theta->size(), 4); }},
      {"--criterion me-opt --sdp-epsilon 0.5", false,
       [](auto& o) { EXPECT_EQ(F(o).selection.sdp.epsilon, 0.5); }},
      {"--eco-r model-based", false,
       [](auto& o) { EXPECT_EQ(F(o).eco_r.mode, EcoRMode::kModelBased); }},
      // Continuous data (state_dim 1, action_dim 1).
      {"--sigma 0.5", true, [](auto& o) { EXPECT_EQ(C(o).covariance(0, 0), 0.25); }},
      {"--diagonal-gain", true,
       [](auto& o) { EXPECT_EQ(C(o).gain, GainStructure::kDiagonal); }},
      {"--policy rbf", true,
       [](auto& o) { EXPECT_EQ(C(o).policy, ContinuousPolicyModel::kGaussianRbf); }},
      {"--policy rbf --rbf-centres 7", true,
       [](auto& o) { EXPECT_EQ(C(o).rbf.centres_per_dim, 7); }},
      {"--policy rbf --rbf-width 0.3", true, [](auto& o) { EXPECT_EQ(C(o).rbf.width, 0.3); }},
      {"--policy rbf --rbf-bias", true, [](auto& o) { EXPECT_TRUE(C(o).rbf.bias); }},
      {"--policy rbf --sigma 2", true, [](auto& o) { EXPECT_EQ(C(o).covariance(0, 0), 4.0); }},
      {"--bc-ridge 0.1", true, [](auto& o) { EXPECT_EQ(C(o).bc_ridge, 0.1); }},
      {"--l2 0.2", true, [](auto& o) { EXPECT_EQ(C(o).bc_ridge, 0.2); }},
      {"--theta " + theta1, true, [](auto& o) { EXPECT_EQ((*C(o).theta)(0), -0.75); }},
      {"--value-estimator authors", true,
       [](auto& o) { EXPECT_EQ(C(o).value_estimator, ValueEstimator::kAuthors); }},
      {"--value-neighbors 4", true, [](auto& o) { EXPECT_EQ(C(o).value_neighbors, 4); }},
      {"--value-bandwidth 0.7", true, [](auto& o) { EXPECT_EQ(C(o).value_bandwidth, 0.7); }},
      {"--value-bandwidth-rule adaptive", true,
       [](auto& o) { EXPECT_EQ(C(o).value_bandwidth_rule, ValueBandwidthRule::kAdaptive); }},
      {"--value-bandwidth-rule scale", true,
       [](auto& o) { EXPECT_EQ(C(o).value_bandwidth_rule, ValueBandwidthRule::kStateScale); }},
      {"--absorbing-rule authors", true,
       [](auto& o) { EXPECT_EQ(C(o).absorbing.rule, AbsorbingRule::kAuthors); }},
      {"--absorbing-rule none", true,
       [](auto& o) { EXPECT_EQ(C(o).absorbing.rule, AbsorbingRule::kNone); }},
      {"--absorbing-margin 0.5", true, [](auto& o) { EXPECT_EQ(C(o).absorbing.margin, 0.5); }},
      {"--generalize none", true,
       [](auto& o) { EXPECT_EQ(C(o).generalize.method, Generalization::kNone); }},
      {"--generalize reward-basis-scaled", true,
       [](auto& o) {
         EXPECT_EQ(C(o).generalize.method, Generalization::kRewardBasisScaled);
       }},
      {"--basis-size 9", true, [](auto& o) { EXPECT_EQ(C(o).generalize.basis_size, 9); }},
      {"--holdout-folds 0", true, [](auto& o) { EXPECT_EQ(C(o).holdout.folds, 0); }},
      {"--holdout-folds 3", true, [](auto& o) { EXPECT_EQ(C(o).holdout.folds, 3); }},
      {"--neighbors 3", true, [](auto& o) { EXPECT_EQ(C(o).knn.num_neighbors, 3); }},
      {"--state-bandwidth 2", true, [](auto& o) { EXPECT_EQ(C(o).knn.state_bandwidth, 2.0); }},
      {"--action-bandwidth 3", true,
       [](auto& o) { EXPECT_EQ(C(o).knn.action_bandwidth, 3.0); }},
      {"--penalize", true, [](auto& o) { EXPECT_TRUE(C(o).knn.penalty.enabled); }},
      {"--penalize --alpha 0", true, [](auto& o) { EXPECT_EQ(C(o).knn.penalty.alpha, 0.0); }},
      {"--penalize --alpha 0.3", true, [](auto& o) { EXPECT_EQ(C(o).knn.penalty.alpha, 0.3); }},
      {"--penalize --penalty-neighbors 6", true,
       [](auto& o) { EXPECT_EQ(C(o).knn.penalty.num_neighbors, 6); }},
      {"--penalize --penalty-bandwidth 1.5", true,
       [](auto& o) { EXPECT_EQ(C(o).knn.penalty.bandwidth, 1.5); }},
      {"--max-samples 100", true, [](auto& o) { EXPECT_EQ(C(o).max_samples, 100); }},
  };
  // Options of both domains (the same field of CrIrlOptions and
  // ContinuousCrIrlOptions): each case on finite and on continuous data.
  for (const std::vector<FlagCase>& both : {
           BothDomains("--criterion tr-heu",
                       [](auto& o) {
                         EXPECT_EQ(o.selection.criterion, Criterion::kTraceHeuristic);
                       }),
           BothDomains("--criterion tr-opt",
                       [](auto& o) { EXPECT_EQ(o.selection.criterion, Criterion::kTraceOpt); }),
           BothDomains("--solver dense", [](auto& o) { EXPECT_EQ(o.solver, SolverPath::kDense); }),
           BothDomains("--solver reduced",
                       [](auto& o) { EXPECT_EQ(o.solver, SolverPath::kReduced); }),
           BothDomains("--eco-q-tolerance 0.01",
                       [](auto& o) { EXPECT_EQ(o.eco_q.relative_tolerance, 0.01); }),
           BothDomains("--eco-r-tolerance 0.02",
                       [](auto& o) { EXPECT_EQ(o.eco_r.relative_tolerance, 0.02); }),
           BothDomains("--definiteness-ratio 0",
                       [](auto& o) { EXPECT_EQ(o.selection.definiteness_ratio, 0.0); }),
           BothDomains("--criterion tr-heu --definiteness-ratio 0.4",
                       [](auto& o) { EXPECT_EQ(o.selection.definiteness_ratio, 0.4); }),
           BothDomains("--bootstrap 20", [](auto& o) { EXPECT_EQ(o.bootstrap.replicates, 20); }),
           BothDomains("--bootstrap 5 --bootstrap-level 0.8",
                       [](auto& o) {
                         EXPECT_EQ(o.bootstrap.replicates, 5);
                         EXPECT_EQ(o.bootstrap.level, 0.8);
                       }),
           BothDomains("--bootstrap 3 --seed 7", [](auto& o) { EXPECT_EQ(o.bootstrap.seed, 7u); }),
       }) {
    cases.insert(cases.end(), both.begin(), both.end());
  }
  return cases;
}

TEST(SpecFlags, EveryFlagResolvesTheSameInProcessAndRemotely) {
  for (const FlagCase& c : Cases()) {
    SCOPED_TRACE(c.args + (c.continuous ? " (continuous)" : " (finite)"));
    const v1::DatasetHeader header = c.continuous ? ContinuousHeader(1, 1) : FiniteHeader(2, 2);
    absl::StatusOr<convert::JobOptions> local = InProcess(c.args, header);
    absl::StatusOr<convert::JobOptions> remote = Remote(c.args, header);
    ASSERT_TRUE(local.ok()) << local.status();
    ASSERT_TRUE(remote.ok()) << remote.status();
    EXPECT_EQ(Describe(*local), Describe(*remote));
    c.check(*local);
    c.check(*remote);
    // And the flag changed something: it is not the defaults.
    absl::StatusOr<convert::JobOptions> defaults = InProcess("", header);
    ASSERT_TRUE(defaults.ok()) << defaults.status();
    EXPECT_NE(Describe(*local), Describe(*defaults));
  }
}

TEST(SpecFlags, EveryFlagIsCovered) {
  // A flag added to AddSpecFlags without a case above fails here.
  Parsed p("");
  std::string all;
  for (const FlagCase& c : Cases()) all += " " + c.args;
  for (const CLI::Option* option : p.app.get_options()) {
    const std::string name = option->get_name();
    if (name == "--help") continue;
    EXPECT_THAT(all, HasSubstr(name + " ")) << name << " has no case";
  }
}

TEST(SpecFlags, BadBootstrapValuesNameTheFlagBothWays) {
  for (const char* args : {"--bootstrap 4 --bootstrap-level 0", "--bootstrap 4 --bootstrap-level 1",
                           "--bootstrap 4 --bootstrap-level nan"}) {
    SCOPED_TRACE(args);
    const absl::Status local = InProcess(args, FiniteHeader(2, 2)).status();
    testutil::ExpectInvalid(local, "--bootstrap-level (bootstrap.level): ");
    EXPECT_THAT(std::string(local.message()), HasSubstr("must be in (0, 1)"));
    const absl::Status remote = Remote(args, ContinuousHeader(1, 1)).status();
    EXPECT_THAT(remote, testutil::StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr("spec.bootstrap_level: ")));
  }
  testutil::ExpectInvalid(InProcess("--bootstrap 1", FiniteHeader(2, 2)).status(),
                          "--bootstrap (bootstrap.replicates): 1 must be 0 (off) or >= 2");
  EXPECT_THAT(Remote("--bootstrap -3", FiniteHeader(2, 2)).status(),
              testutil::StatusIs(absl::StatusCode::kInvalidArgument,
                                 HasSubstr("spec.bootstrap_replicates: -3")));
}

TEST(SpecFlags, DefaultsAreTheSolverDefaults) {
  absl::StatusOr<convert::JobOptions> f = InProcess("", FiniteHeader(2, 2));
  ASSERT_TRUE(f.ok()) << f.status();
  CrIrlOptions finite;
  finite.completion.absorbing_state = -1;
  EXPECT_EQ(Describe(*f), Describe(convert::JobOptions(finite)));
  absl::StatusOr<convert::JobOptions> c = InProcess("", ContinuousHeader(1, 1));
  ASSERT_TRUE(c.ok()) << c.status();
  ContinuousCrIrlOptions continuous;
  continuous.covariance = Matrix::Identity(1, 1);
  EXPECT_EQ(Describe(*c), Describe(convert::JobOptions(continuous)));
}

TEST(SpecFlags, OneSigmaSpreadsOverEveryActionComponent) {
  absl::StatusOr<convert::JobOptions> o = InProcess("--sigma 2", ContinuousHeader(1, 3));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(C(*o).covariance, 4.0 * Matrix::Identity(3, 3));
  o = InProcess("--sigma 1,2,3", ContinuousHeader(1, 3));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(C(*o).covariance(2, 2), 9.0);
  testutil::ExpectInvalid(InProcess("--sigma 1,2", ContinuousHeader(1, 3)).status(),
                          "--sigma: 2 values, but the data has action_dim = 3");
}

TEST(SpecFlags, AFlagOfTheOtherDomainIsRefusedByName) {
  testutil::ExpectInvalid(InProcess("--alpha 0.3", FiniteHeader(2, 2)).status(),
                          "--alpha applies to continuous datasets only");
  testutil::ExpectInvalid(InProcess("--occupancy monte-carlo", ContinuousHeader(1, 1)).status(),
                          "--occupancy applies to finite datasets only");
  testutil::ExpectInvalid(InProcess("--unvisited-penalty 1", ContinuousHeader(1, 1)).status(),
                          "(continuous: --penalize)");
}

// Values that the wire would read as "the default": refused by name instead
// of quietly becoming the default on a server.
TEST(SpecFlags, ZeroThatTheWireReadsAsDefaultIsRefused) {
  for (const char* args : {"--neighbors 0", "--state-bandwidth 0", "--action-bandwidth 0",
                           "--penalty-neighbors 0", "--penalty-bandwidth 0",
                           "--policy rbf --rbf-centres 0", "--eco-q-tolerance 0",
                           "--eco-r-tolerance 0"}) {
    SCOPED_TRACE(args);
    const std::string flag = std::string(args).substr(std::string(args).rfind("--"));
    testutil::ExpectInvalid(InProcess(args, ContinuousHeader(1, 1)).status(),
                            flag.substr(0, flag.find(' ')) + " (");
  }
}

TEST(SpecFlags, SolverErrorsNameTheFlagAndTheOption) {
  // In process: the solver's option; remotely: the wire field.
  testutil::ExpectInvalid(InProcess("--penalize --alpha 2", ContinuousHeader(1, 1)).status(),
                          "--alpha (penalty.alpha): 2 is outside");
  Parsed p("--policy rbf --rbf-width -1");
  absl::StatusOr<v1::JobSpec> spec = BuildSpec(p.flags, ContinuousHeader(1, 1));
  ASSERT_TRUE(spec.ok()) << spec.status();
  const absl::Status remote =
      NameSpecFlag(convert::ToJobOptions(*spec, ContinuousHeader(1, 1)).status());
  EXPECT_THAT(std::string(remote.message()), HasSubstr("--rbf-width (spec.gaussian_rbf.width)"));
  testutil::ExpectInvalid(InProcess("--policy rbf --rbf-width -1", ContinuousHeader(1, 1)).status(),
                          "--rbf-width (rbf.width)");
}

// A failed job's message names the wire fields of convert::ForClient's
// table: NameTheFlag gives each its flag, at the start and inside advice.
TEST(SpecFlags, EveryWireFieldAFailedJobNamesGetsItsFlag) {
  const absl::Status failed = convert::ForClient(absl::FailedPreconditionError(
      "selection.sdp: no solution; loosen eco_q.relative_tolerance or raise penalty.alpha"));
  EXPECT_EQ(NameTheFlag(failed).message(),
            "--sdp-epsilon (spec.sdp_epsilon): no solution; loosen --eco-q-tolerance or raise "
            "--alpha");
  EXPECT_EQ(NameTheFlag(absl::UnknownError("spec.criterion: 9 is not a Criterion")).message(),
            "--criterion (spec.criterion): 9 is not a Criterion");
  ASSERT_FALSE(convert::CoreOptionFields().empty());
  for (const convert::CoreOptionField& f : convert::CoreOptionFields()) {
    const std::string field(f.spec_field);
    const absl::Status named = NameTheFlag(absl::InvalidArgumentError(field + ": bad"));
    EXPECT_THAT(std::string(named.message()), testing::MatchesRegex("--[a-z0-9-]+ \\(" + field +
                                                                   "\\): bad"))
        << f.core_path;
  }
}

}  // namespace
}  // namespace crirl::cli
