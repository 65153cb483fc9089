// proto/convert/job_spec: what a wire JobSpec means as core options.
#include "proto/convert/job_spec.h"

#include <cstring>
#include <limits>
#include <string>

#include "core/envs/taxi.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/proto/convert/convert_fixtures.h"
#include "tests/support/dataset_headers.h"
#include "tests/support/status_matchers.h"

namespace crirl::convert {
namespace {

using ::crirl::testutil::ContinuousHeader;
using ::crirl::testutil::ExpectInvalid;

// A penalised kNN spec with every field but alpha.
v1::JobSpec PenalizedSpec() {
  v1::JobSpec spec;
  spec.mutable_knn()->set_penalize(true);
  return spec;
}

TEST(ToContinuousOptions, ExplicitAlphaZeroIsAlphaZero) {
  v1::JobSpec spec = PenalizedSpec();
  spec.mutable_knn()->set_alpha(0.0);
  absl::StatusOr<ContinuousCrIrlOptions> o = ToContinuousOptions(spec, ContinuousHeader(1, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_TRUE(o->knn.penalty.enabled);
  EXPECT_EQ(o->knn.penalty.alpha, 0.0);
}

TEST(ToContinuousOptions, UnsetAlphaIsTheCoreDefault) {
  absl::StatusOr<ContinuousCrIrlOptions> o =
      ToContinuousOptions(PenalizedSpec(), ContinuousHeader(1, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->knn.penalty.alpha, KnnRewardOptions{}.penalty.alpha);
  EXPECT_EQ(o->knn.penalty.alpha, 0.5);
}

// The bytes an older client (alpha a plain proto3 double) puts on the wire:
// a non-zero alpha is field 5, fixed64; alpha 0 is not sent at all. Both
// keep their meaning under field presence.
TEST(ToContinuousOptions, OldClientSpecsKeepTheirMeaning) {
  auto knn_bytes = [](double alpha) {
    std::string bytes;
    bytes.push_back(0x20);  // field 4 (penalize), varint
    bytes.push_back(0x01);
    if (alpha != 0.0) {
      bytes.push_back(0x29);  // field 5 (alpha), fixed64
      char raw[8];
      std::memcpy(raw, &alpha, sizeof raw);  // little-endian hosts only
      bytes.append(raw, sizeof raw);
    }
    return bytes;
  };
  for (const double sent : {0.4, 0.0}) {
    v1::JobSpec spec;
    ASSERT_TRUE(spec.mutable_knn()->ParseFromString(knn_bytes(sent)));
    absl::StatusOr<ContinuousCrIrlOptions> o = ToContinuousOptions(spec, ContinuousHeader(1, 1));
    ASSERT_TRUE(o.ok()) << o.status();
    EXPECT_EQ(o->knn.penalty.alpha, sent == 0.0 ? 0.5 : sent) << "sent " << sent;
  }
}

TEST(KnnOptions, RoundTripKeepsAlphaZero) {
  KnnRewardOptions options;
  options.penalty.enabled = true;
  options.penalty.alpha = 0.0;
  EXPECT_EQ(ToKnnOptions(FromKnnOptions(options)).penalty.alpha, 0.0);
}

// The options `crirl solve` had in-process only (JobSpec fields 18-23).
TEST(ToJobOptions, OccupancyAndValueOptionsReachTheSolver) {
  v1::JobSpec finite;
  finite.set_occupancy(v1::OCCUPANCY_ESTIMATOR_MONTE_CARLO);
  absl::StatusOr<CrIrlOptions> f = ToFiniteOptions(finite, testutil::FiniteHeader(2, 2));
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->occupancy, OccupancyEstimator::kMonteCarlo);

  v1::JobSpec continuous;
  continuous.set_value_estimator(v1::VALUE_ESTIMATOR_AUTHORS);
  continuous.set_value_neighbors(3);
  continuous.set_value_bandwidth(0.5);
  continuous.set_value_bandwidth_rule(v1::VALUE_BANDWIDTH_RULE_SCALE);
  continuous.set_max_samples(50);
  absl::StatusOr<ContinuousCrIrlOptions> c = ToContinuousOptions(continuous, ContinuousHeader(1, 1));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->value_estimator, ValueEstimator::kAuthors);
  EXPECT_EQ(c->value_neighbors, 3);
  EXPECT_EQ(c->value_bandwidth, 0.5);
  EXPECT_EQ(c->value_bandwidth_rule, ValueBandwidthRule::kStateScale);
  EXPECT_EQ(c->max_samples, 50);
  // Unset: the core's defaults.
  c = ToContinuousOptions(v1::JobSpec(), ContinuousHeader(1, 1));
  ASSERT_TRUE(c.ok()) << c.status();
  const ContinuousCrIrlOptions defaults;
  EXPECT_EQ(c->value_neighbors, defaults.value_neighbors);
  EXPECT_EQ(c->value_bandwidth_rule, defaults.value_bandwidth_rule);
  EXPECT_EQ(c->max_samples, defaults.max_samples);
}

TEST(ToJobOptions, FieldsOfTheOtherDomainAreRefusedByName) {
  v1::JobSpec spec;
  spec.set_value_neighbors(3);
  testutil::ExpectInvalid(ToFiniteOptions(spec, testutil::FiniteHeader(2, 2)).status(),
                          "spec.value_neighbors: only applies to continuous datasets");
  spec = v1::JobSpec();
  spec.set_max_samples(10);
  testutil::ExpectInvalid(ToFiniteOptions(spec, testutil::FiniteHeader(2, 2)).status(),
                          "spec.max_samples");
  spec = v1::JobSpec();
  spec.set_occupancy(v1::OCCUPANCY_ESTIMATOR_MONTE_CARLO);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.occupancy: only applies to finite datasets");
}

TEST(ToContinuousOptions, BadValueOptionsNameTheField) {
  v1::JobSpec spec;
  spec.set_value_neighbors(0);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.value_neighbors: 0 must be >= 1");
  spec = v1::JobSpec();
  spec.set_value_bandwidth(-1);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.value_bandwidth");
  spec = v1::JobSpec();
  spec.set_max_samples(0);
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.max_samples: 0 must be >= 1");
  spec = v1::JobSpec();
  spec.set_value_estimator(static_cast<v1::ValueEstimator>(9));
  testutil::ExpectInvalid(ToContinuousOptions(spec, ContinuousHeader(1, 1)).status(),
                          "spec.value_estimator: unknown value 9");
}

// ------------------------------------------------------------ options

TEST(ToFiniteOptions, DefaultsForAnEmptySpec) {
  auto o = ToFiniteOptions(v1::JobSpec(), Taxi().header);
  ASSERT_TRUE(o.ok()) << o.status();
  const CrIrlOptions d;
  EXPECT_EQ(o->eps, 0.0);
  EXPECT_FALSE(o->theta.has_value());
  EXPECT_EQ(o->bc.l2, d.bc.l2);
  EXPECT_EQ(o->eco_r.mode, EcoRMode::kModelFree);
  EXPECT_EQ(o->selection.criterion, Criterion::kTraceProjection);
  EXPECT_EQ(o->eco_q.relative_tolerance, d.eco_q.relative_tolerance);
  EXPECT_EQ(o->eco_r.relative_tolerance, d.eco_r.relative_tolerance);
  EXPECT_EQ(o->selection.definiteness_ratio, d.selection.definiteness_ratio);
  EXPECT_FALSE(o->completion.unvisited_penalty.has_value());
  EXPECT_EQ(o->completion.absorbing_state, taxi::kAbsorbingState);

  auto none = ToFiniteOptions(v1::JobSpec(), SmallFiniteHeader());
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->completion.absorbing_state, -1);
}

TEST(ToFiniteOptions, MapsEveryField) {
  v1::JobSpec spec;
  spec.mutable_boltzmann()->set_eps(0.1);
  for (int i = 0; i < taxi::kNumActions * taxi::kNumFeatures; ++i) spec.add_theta(0.01 * i);
  spec.set_bc_l2(1e-3);
  spec.set_eco_r_mode(v1::ECO_R_MODE_MODEL_BASED);
  spec.set_criterion(v1::CRITERION_TR_HEU);
  spec.set_eco_q_tolerance(1e-5);
  spec.set_eco_r_tolerance(1e-8);
  spec.set_definiteness_ratio(0.0);  // explicitly set: the strict rule
  spec.set_unvisited_penalty(-5.0);
  auto o = ToFiniteOptions(spec, Taxi().header);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->eps, 0.1);
  ASSERT_TRUE(o->theta.has_value());
  EXPECT_EQ(o->theta->size(), taxi::kNumActions * taxi::kNumFeatures);
  EXPECT_DOUBLE_EQ((*o->theta)(7), 0.07);
  EXPECT_EQ(o->bc.l2, 1e-3);
  EXPECT_EQ(o->eco_r.mode, EcoRMode::kModelBased);
  EXPECT_EQ(o->selection.criterion, Criterion::kTraceHeuristic);
  EXPECT_EQ(o->eco_q.relative_tolerance, 1e-5);
  EXPECT_EQ(o->eco_r.relative_tolerance, 1e-8);
  EXPECT_EQ(o->selection.definiteness_ratio, 0.0);
  EXPECT_EQ(o->completion.unvisited_penalty, -5.0);

  spec.set_eco_r_mode(v1::ECO_R_MODE_MODEL_FREE);
  spec.set_criterion(v1::CRITERION_TR_PROJ);
  o = ToFiniteOptions(spec, Taxi().header);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->eco_r.mode, EcoRMode::kModelFree);
  EXPECT_EQ(o->selection.criterion, Criterion::kTraceProjection);
}

TEST(ToFiniteOptions, OneHotThetaSizeWithoutFeatures) {
  v1::JobSpec spec;
  for (int i = 0; i < 4 * 2; ++i) spec.add_theta(0.0);
  EXPECT_TRUE(ToFiniteOptions(spec, SmallFiniteHeader()).ok());
  spec.add_theta(0.0);
  ExpectInvalid(ToFiniteOptions(spec, SmallFiniteHeader()).status(), "spec.theta");
}

TEST(ToFiniteOptions, GaussianPolicyOnFiniteDataIsInvalid) {
  v1::JobSpec spec;
  spec.mutable_gaussian_linear()->add_sigma(1.0);
  ExpectInvalid(ToFiniteOptions(spec, Taxi().header).status(), "spec.policy");
}

TEST(ToFiniteOptions, ContinuousHeaderIsInvalid) {
  ExpectInvalid(ToFiniteOptions(v1::JobSpec(), SmallContinuousHeader()).status(),
                "spec.dataset_id");
}

struct BadSpecCase {
  const char* name;
  void (*mutate)(v1::JobSpec*);
  const char* field;
};

class ToFiniteOptionsBadSpec : public ::testing::TestWithParam<BadSpecCase> {};

TEST_P(ToFiniteOptionsBadSpec, IsInvalidArgumentNamingTheField) {
  v1::JobSpec spec;
  GetParam().mutate(&spec);
  const absl::Status st = ToFiniteOptions(spec, Taxi().header).status();
  ExpectInvalid(st, GetParam().field);
}

INSTANTIATE_TEST_SUITE_P(
    Fields, ToFiniteOptionsBadSpec,
    ::testing::Values(
        BadSpecCase{"EpsOne", [](v1::JobSpec* s) { s->mutable_boltzmann()->set_eps(1.0); },
                    "spec.boltzmann.eps"},
        BadSpecCase{"EpsNegative",
                    [](v1::JobSpec* s) { s->mutable_boltzmann()->set_eps(-0.1); },
                    "spec.boltzmann.eps"},
        BadSpecCase{"EpsNaN", [](v1::JobSpec* s) { s->mutable_boltzmann()->set_eps(kNaN); },
                    "spec.boltzmann.eps"},
        BadSpecCase{"ThetaSize", [](v1::JobSpec* s) { s->add_theta(1.0); }, "spec.theta"},
        BadSpecCase{"ThetaNaN",
                    [](v1::JobSpec* s) {
                      for (int i = 0; i < taxi::kNumActions * taxi::kNumFeatures; ++i) s->add_theta(i == 3 ? kNaN : 0.0);
                    },
                    "spec.theta[3]"},
        BadSpecCase{"BcL2Negative", [](v1::JobSpec* s) { s->set_bc_l2(-1.0); }, "spec.bc_l2"},
        BadSpecCase{"BcL2Inf", [](v1::JobSpec* s) { s->set_bc_l2(kInf); }, "spec.bc_l2"},
        BadSpecCase{"EcoRMode",
                    [](v1::JobSpec* s) { s->set_eco_r_mode(static_cast<v1::EcoRMode>(9)); },
                    "spec.eco_r_mode"},
        BadSpecCase{"Criterion",
                    [](v1::JobSpec* s) { s->set_criterion(static_cast<v1::Criterion>(7)); },
                    "spec.criterion"},
        BadSpecCase{"EcoQTolNegative", [](v1::JobSpec* s) { s->set_eco_q_tolerance(-1e-6); },
                    "spec.eco_q_tolerance"},
        BadSpecCase{"EcoQTolOne", [](v1::JobSpec* s) { s->set_eco_q_tolerance(1.0); },
                    "spec.eco_q_tolerance"},
        BadSpecCase{"EcoRTolNaN", [](v1::JobSpec* s) { s->set_eco_r_tolerance(kNaN); },
                    "spec.eco_r_tolerance"},
        BadSpecCase{"EcoRTolLarge", [](v1::JobSpec* s) { s->set_eco_r_tolerance(2.0); },
                    "spec.eco_r_tolerance"},
        BadSpecCase{"RatioLarge", [](v1::JobSpec* s) { s->set_definiteness_ratio(1.5); },
                    "spec.definiteness_ratio"},
        BadSpecCase{"RatioNegative", [](v1::JobSpec* s) { s->set_definiteness_ratio(-0.1); },
                    "spec.definiteness_ratio"},
        BadSpecCase{"PenaltyInf", [](v1::JobSpec* s) { s->set_unvisited_penalty(-kInf); },
                    "spec.unvisited_penalty"},
        BadSpecCase{"KnnOnFinite", [](v1::JobSpec* s) { s->mutable_knn()->set_neighbors(3); },
                    "spec.knn"}),
    [](const ::testing::TestParamInfo<BadSpecCase>& info) { return info.param.name; });


// GaussianRbfPolicySpec -> the RBF options of eq. (5.8); 0 fields = defaults.

TEST(ToContinuousOptions, GaussianRbfSpecSetsThePolicyOptions) {
  v1::JobSpec spec;
  v1::GaussianRbfPolicySpec* r = spec.mutable_gaussian_rbf();
  r->set_centres_per_dim(4);
  r->set_width(0.25);
  r->set_sigma(0.1);
  r->set_bias(true);
  for (int i = 0; i < 4 * 4 + 1; ++i) spec.add_theta(0.5);
  auto o = ToContinuousOptions(spec, SmallContinuousHeader(2, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->policy, ContinuousPolicyModel::kGaussianRbf);
  EXPECT_EQ(o->rbf.centres_per_dim, 4);
  EXPECT_EQ(o->rbf.width, 0.25);
  EXPECT_TRUE(o->rbf.bias);
  ASSERT_EQ(o->covariance.rows(), 1);
  EXPECT_DOUBLE_EQ(o->covariance(0, 0), 0.01);
  ASSERT_TRUE(o->theta.has_value());
  EXPECT_EQ(o->theta->size(), 17);

  // All zero: the core's defaults (5 per dimension, grid width, sigma 1).
  v1::JobSpec defaults;
  defaults.mutable_gaussian_rbf();
  o = ToContinuousOptions(defaults, SmallContinuousHeader(2, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->rbf.centres_per_dim, RbfPolicyOptions().centres_per_dim);
  EXPECT_EQ(o->rbf.width, 0.0);
  EXPECT_FALSE(o->rbf.bias);
  EXPECT_EQ(o->covariance(0, 0), 1.0);

  // No policy: the linear one, as before.
  o = ToContinuousOptions(v1::JobSpec(), SmallContinuousHeader(2, 1));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->policy, ContinuousPolicyModel::kGaussianLinear);
}

// Its square is the variance: a sigma whose square overflows (1e200: it was
// "spec: covariance") or underflows to 0 (1e-200: it was accepted and the
// job failed later) is refused on its field.
TEST(ToContinuousOptions, SigmaWhoseSquareIsNoNormalDoubleNamesTheField) {
  for (const double sigma : {1e200, 1e-200, 0.0, kInf}) {
    v1::JobSpec spec;
    spec.mutable_gaussian_linear()->add_sigma(sigma);
    const absl::Status st = ToContinuousOptions(spec, SmallContinuousHeader(1, 1)).status();
    ExpectInvalid(st, "spec.gaussian_linear.sigma[0]");
    EXPECT_NE(std::string(st.message()).find("must be in [1e-100, 1e+100]"), std::string::npos)
        << st;
  }
  v1::JobSpec fine;
  fine.mutable_gaussian_linear()->add_sigma(1e-50);
  EXPECT_TRUE(ToContinuousOptions(fine, SmallContinuousHeader(1, 1)).ok());
}

// The kNN extension's checks are the core's; their errors name the spec's
// fields, not the core's (penalty.alpha).
TEST(ToContinuousOptions, BadKnnSpecNamesTheWireField) {
  v1::JobSpec spec;
  spec.mutable_knn()->set_alpha(2.0);
  absl::Status st = ToContinuousOptions(spec, SmallContinuousHeader(1, 1)).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(st.message(), "spec.knn.alpha: 2 is outside [0, 1]");
  spec.mutable_knn()->set_alpha(0.5);
  spec.mutable_knn()->set_penalty_bandwidth(-1.0);
  st = ToContinuousOptions(spec, SmallContinuousHeader(1, 1)).status();
  EXPECT_EQ(st.message().substr(0, 27), "spec.knn.penalty_bandwidth:") << st;
}

TEST(ToContinuousOptions, BadGaussianRbfSpecNamesTheField) {
  auto bad = [](void (*mutate)(v1::JobSpec*), int32_t state_dim, int32_t action_dim,
                const std::string& field) {
    v1::JobSpec spec;
    spec.mutable_gaussian_rbf();
    mutate(&spec);
    ExpectInvalid(ToContinuousOptions(spec, SmallContinuousHeader(state_dim, action_dim)).status(),
                  field);
  };
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_centres_per_dim(-1); }, 2, 1,
      "spec.gaussian_rbf.centres_per_dim");
  // 100^2 = 10000 centres exceed the 4096 limit.
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_centres_per_dim(100); }, 2, 1,
      "spec.gaussian_rbf.centres_per_dim");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_width(-0.5); }, 2, 1,
      "spec.gaussian_rbf.width");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_width(kNaN); }, 2, 1,
      "spec.gaussian_rbf.width");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_sigma(-1.0); }, 2, 1,
      "spec.gaussian_rbf.sigma");
  bad([](v1::JobSpec* s) { s->mutable_gaussian_rbf()->set_sigma(1e200); }, 2, 1,
      "spec.gaussian_rbf.sigma");
  bad([](v1::JobSpec* s) { s->add_theta(1.0); }, 2, 1, "spec.theta");
  bad([](v1::JobSpec*) {}, 2, 2, "spec.gaussian_rbf");
  v1::JobSpec spec;
  spec.mutable_gaussian_rbf();
  ExpectInvalid(ToFiniteOptions(spec, Taxi().header).status(), "spec.policy");
}


TEST(ForClient, CoreOptionPathsBecomeTheSpecFieldsAClientSets) {
  const absl::Status core = absl::FailedPreconditionError(
      "selection: the ECO-R space is empty (every reward over D moves the policy gradient); loosen "
      "eco_q.relative_tolerance or supply more demonstrations");
  const absl::Status client = ForClient(core);
  EXPECT_EQ(client.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(client.message(),
            "selection: the ECO-R space is empty (every reward over D moves the policy gradient); loosen "
            "spec.eco_q_tolerance or supply more demonstrations; with one-hot (tabular) features upload the "
            "dataset's state features (header.finite.state_features, e.g. the features.csv of `crirl taxi "
            "generate`), or set spec.eco_r_mode model-based");
  EXPECT_EQ(ForClient(absl::InvalidArgumentError("raise selection.definiteness_ratio or penalty.alpha; rbf.width"))
                .message(),
            "raise spec.definiteness_ratio or spec.knn.alpha; spec.gaussian_rbf.width");
  EXPECT_EQ(ForClient(absl::InternalError("no option here")).message(), "no option here");
  EXPECT_TRUE(ForClient(absl::OkStatus()).ok());
}

}  // namespace
}  // namespace crirl::convert
