// server/http: the job page's `crirl submit` line and the HTTP status map.
#include "server/http/reproduce_command.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/http/http_response.h"

namespace crirl::http {
namespace {

using ::testing::HasSubstr;

TEST(ReproduceCommand, ShellQuotesOnlyWhatNeedsIt) {
  EXPECT_EQ(ShellQuote("sha256:ab12"), "sha256:ab12");
  EXPECT_EQ(ShellQuote("0.1"), "0.1");
  EXPECT_EQ(ShellQuote("k=v w"), "'k=v w'");
  EXPECT_EQ(ShellQuote("it's"), "'it'\\''s'");
  EXPECT_EQ(ShellQuote("<script>$(rm -rf)</script>"), "'<script>$(rm -rf)</script>'");
  EXPECT_EQ(ShellQuote(""), "''");
}

TEST(ReproduceCommand, FiniteSpecBecomesTheSubmitFlags) {
  v1::JobSpec spec;
  spec.set_dataset_id("sha256:00ff");
  spec.mutable_boltzmann()->set_eps(0.1);
  spec.set_criterion(v1::CRITERION_TR_HEU);
  spec.set_eco_r_mode(v1::ECO_R_MODE_MODEL_BASED);
  spec.set_solver(v1::SOLVER_PATH_DENSE);
  spec.set_occupancy(v1::OCCUPANCY_ESTIMATOR_STATE_TIMES_POLICY);
  spec.set_definiteness_ratio(0.25);
  spec.set_bc_l2(1e-3);
  spec.set_seed(7);
  (*spec.mutable_labels())["z"] = "last";
  (*spec.mutable_labels())["a"] = "it's";
  const ReproduceCommand c = ReproduceCommandOf(spec, "127.0.0.1:50051");
  EXPECT_EQ(c.line,
            "crirl submit --server 127.0.0.1:50051 --dataset sha256:00ff --eps 0.1 --l2 0.001 "
            "--eco-r model-based --criterion tr-heu --solver dense --definiteness-ratio 0.25 "
            "--occupancy state-times-policy --seed 7 --label 'a=it'\\''s' --label z=last");
  EXPECT_TRUE(c.notes.empty());
}

TEST(ReproduceCommand, ContinuousSpecAndThetaNote) {
  v1::JobSpec spec;
  spec.set_dataset_id("sha256:01");
  spec.mutable_gaussian_linear()->add_sigma(0.5);
  spec.mutable_gaussian_linear()->add_sigma(0.25);
  spec.mutable_knn()->set_neighbors(3);
  spec.mutable_knn()->set_penalize(true);
  spec.mutable_knn()->set_alpha(0);
  spec.set_generalize(v1::GENERALIZATION_NONE);
  spec.set_value_bandwidth_rule(v1::VALUE_BANDWIDTH_RULE_MEDIAN);
  spec.add_theta(1.5);
  spec.add_theta(-2);
  const ReproduceCommand c = ReproduceCommandOf(spec, "");
  EXPECT_EQ(c.line,
            "crirl submit --dataset sha256:01 --sigma 0.5 0.25 --neighbors 3 --penalize --alpha 0 "
            "--value-bandwidth-rule median --generalize none --theta theta.csv");
  ASSERT_EQ(c.notes.size(), 1u);
  EXPECT_THAT(c.notes[0], HasSubstr("2 theta values"));
}

TEST(HttpResponse, GrpcCodesMapToHttpStatuses) {
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::OK), 200);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::INVALID_ARGUMENT), 400);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::OUT_OF_RANGE), 400);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::UNAUTHENTICATED), 401);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::PERMISSION_DENIED), 403);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::NOT_FOUND), 404);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::ALREADY_EXISTS), 409);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::FAILED_PRECONDITION), 412);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::RESOURCE_EXHAUSTED), 429);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::UNIMPLEMENTED), 501);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::UNAVAILABLE), 503);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::DEADLINE_EXCEEDED), 504);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::INTERNAL), 500);
  EXPECT_EQ(HttpStatusOf(grpc::StatusCode::DATA_LOSS), 500);
  EXPECT_STREQ(CodeName(grpc::StatusCode::NOT_FOUND), "NOT_FOUND");
  EXPECT_STREQ(CodeName(grpc::StatusCode::UNAUTHENTICATED), "UNAUTHENTICATED");
}

}  // namespace
}  // namespace crirl::http
