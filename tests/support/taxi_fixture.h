// The Taxi expert data the jobs, convert and integration tests share: the
// expert (fitted once per process: the slow part), episodes sampled from it
// by seed, and the same episodes as an upload (header + step chunks) or as
// built canonical content.
#ifndef CRIRL_TESTS_SUPPORT_TAXI_FIXTURE_H_
#define CRIRL_TESTS_SUPPORT_TAXI_FIXTURE_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/envs/taxi_expert.h"
#include "core/finite/trajectory.h"
#include "crirl/v1/crirl.pb.h"
#include "crirl/v1/store.pb.h"

namespace crirl::testutil {

// The default eps = 0 Taxi expert (taxi::MakeExpert()), fitted once.
const taxi::Expert& TaxiExpert();

// `num_episodes` expert episodes (thesis horizon) sampled with `seed`, with
// num_states / num_actions set to Taxi's.
FiniteDataset SampleTaxi(int32_t num_episodes, uint64_t seed);

// A Taxi upload header: sizes, absorbing state, the expert's policy
// features, gamma and horizon, and `metadata`.
v1::DatasetHeader TaxiHeader(const std::map<std::string, std::string>& metadata = {});

// How ToChunks splits steps into chunks.
enum class Chunking { kOneChunk, kOnePerEpisode, kEvery100Steps };

// The dataset's steps as upload chunks (episode ids 0, 1, ...; done on the
// last step of a terminated episode); rewards only when `rewards`.
std::vector<v1::StepChunk> ToChunks(const FiniteDataset& dataset, bool rewards,
                                    Chunking chunking);

struct BuiltDataset {
  v1::DatasetInfo info;
  v1::store::DatasetContent content;
};
// Runs DatasetBuilder over `chunks` (failing the test on any error).
BuiltDataset BuildContent(const v1::DatasetHeader& header,
                          const std::vector<v1::StepChunk>& chunks);

}  // namespace crirl::testutil

#endif  // CRIRL_TESTS_SUPPORT_TAXI_FIXTURE_H_
