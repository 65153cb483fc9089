// Data and store management subcommands of `crirl`:
//
//   convert IN OUT [--format F] [--to F] [--column FIELD=NAME]... [--kind K]
//                  [--num-states N] [--num-actions N] [--gamma G]
//        any trajectory format -> any (csv, tsv, hdf5 = Minari layout,
//        npz = imitation layout, jsonl), by OUT's extension or --to
//   datasets list [--json]          every stored dataset (all pages)
//   datasets show ID [--json]
//   datasets delete ID
//   jobs delete ID
//
// The remote ones take the connection flags of remote_flags.h. Tabular
// output starts with a header line; --json prints the wire messages as JSON
// (proto3 JSON mapping).
#include "client/cli/command_group.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/cli/exit_codes.h"
#include "client/cli/remote_flags.h"
#include "client/cli/trajectory_input.h"
#include "client/cli/wire_text.h"
#include "client/lib/client.h"
#include "core/formats/dataset_reader.h"

namespace crirl::cli {
namespace {

std::string Domain(const v1::DatasetHeader& h) {
  if (h.has_finite()) return absl::StrCat("finite ", h.finite().num_states(), "x", h.finite().num_actions());
  if (h.has_continuous()) {
    return absl::StrCat("continuous ", h.continuous().state_dim(), "+", h.continuous().action_dim());
  }
  return "-";
}

}  // namespace

struct DataState final : CommandGroup {
  // convert
  CLI::App* convert = nullptr;
  std::string in, out, to = "auto";
  TrajectoryInputArgs input;
  int num_states = 0, num_actions = 0;
  double gamma = 0.0;
  bool quiet = false;
  // datasets / jobs
  CLI::App *ds_list = nullptr, *ds_show = nullptr, *ds_delete = nullptr, *job_delete = nullptr;
  RemoteFlags remote;
  std::string id;
  bool json = false;

  int RunConvert() const {
    absl::StatusOr<formats::TrajectoryData> data =
        ReadTrajectoryInput(in, input, num_states, num_actions, gamma);
    if (!data.ok()) return Fail(data.status());
    absl::StatusOr<formats::DatasetFormat> format = formats::ParseDatasetFormat(to);
    if (!format.ok()) return Fail(absl::InvalidArgumentError(absl::StrCat(
        "--to", format.status().message().substr(8))));
    if (absl::Status st = formats::WriteDataset(*data, out, *format); !st.ok()) return Fail(st);
    if (!quiet) {
      const bool finite = formats::IsFinite(*data);
      const int64_t episodes = finite ? std::get<FiniteDataset>(*data).episodes.size()
                                      : std::get<ContinuousDataset>(*data).episodes.size();
      const int64_t steps = finite ? std::get<FiniteDataset>(*data).NumSteps()
                                   : std::get<ContinuousDataset>(*data).NumSteps();
      std::printf("converted %s -> %s: %s data, %lld episodes, %lld steps\n", in.c_str(), out.c_str(),
                  finite ? "finite" : "continuous", static_cast<long long>(episodes),
                  static_cast<long long>(steps));
    }
    return 0;
  }

  int RunDatasetsList() const {
    absl::StatusOr<std::unique_ptr<client::Client>> c = Connect(remote);
    if (!c.ok()) return Fail(c.status());
    v1::ListDatasetsResponse all;
    std::string token;
    do {
      absl::StatusOr<v1::ListDatasetsResponse> page = (*c)->ListDatasets(1000, token);
      if (!page.ok()) return FailRemote(page.status(), remote);
      for (const v1::DatasetInfo& d : page->datasets()) *all.add_datasets() = d;
      token = page->next_page_token();
    } while (!token.empty());
    if (json) {
      std::cout << MessageJson(all) << "\n";
      return 0;
    }
    std::printf("%-73s %-18s %8s %10s %8s %s\n", "DATASET", "DOMAIN", "EPISODES", "STEPS", "MIB", "CREATED");
    for (const v1::DatasetInfo& d : all.datasets()) {
      std::printf("%-73s %-18s %8lld %10lld %8.2f %s\n", d.dataset_id().c_str(), Domain(d.header()).c_str(),
                  static_cast<long long>(d.num_episodes()), static_cast<long long>(d.num_steps()),
                  static_cast<double>(d.size_bytes()) / (1 << 20), TimestampText(d.create_time()).c_str());
    }
    return 0;
  }

  int RunDatasetsShow() const {
    absl::StatusOr<std::unique_ptr<client::Client>> c = Connect(remote);
    if (!c.ok()) return Fail(c.status());
    absl::StatusOr<v1::DatasetInfo> d = (*c)->GetDataset(id);
    if (!d.ok()) return FailRemote(d.status(), remote);
    if (json) {
      std::cout << MessageJson(*d) << "\n";
      return 0;
    }
    const v1::DatasetHeader& h = d->header();
    std::printf("dataset %s\n  domain: %s\n  gamma: %.17g\n  episodes: %lld\n  steps: %lld\n  size: %lld bytes\n  created: %s\n",
                d->dataset_id().c_str(), Domain(h).c_str(), h.gamma(), static_cast<long long>(d->num_episodes()),
                static_cast<long long>(d->num_steps()), static_cast<long long>(d->size_bytes()),
                TimestampText(d->create_time()).c_str());
    if (h.has_finite()) {
      std::printf("  features: %s\n", h.finite().state_features_size() > 0
                                          ? absl::StrCat(h.finite().state_features(0).values_size(), " per state").c_str()
                                          : "one-hot");
      if (h.finite().has_absorbing_state()) std::printf("  absorbing state: %d\n", h.finite().absorbing_state());
    }
    if (h.horizon() > 0) std::printf("  horizon: %d\n", h.horizon());
    for (const auto& [key, value] : h.metadata()) std::printf("  metadata %s: %s\n", key.c_str(), value.c_str());
    return 0;
  }

  int RunDelete(bool dataset) const {
    absl::StatusOr<std::unique_ptr<client::Client>> c = Connect(remote);
    if (!c.ok()) return Fail(c.status());
    absl::Status st = dataset ? (*c)->DeleteDataset(id) : (*c)->Delete(id);
    if (!st.ok()) return FailRemote(st, remote);
    std::printf("deleted %s %s\n", dataset ? "dataset" : "job", id.c_str());
    return 0;
  }
};

std::unique_ptr<CommandGroup> AddDataCommands(CLI::App& app) {
  auto state = std::make_unique<DataState>();
  DataState& s = *state;
  s.convert = s.Runs(app.add_subcommand("convert", "Convert trajectories between formats (csv, tsv, hdf5, minari, d4rl, npz, jsonl)"),
                     [&s] { return s.RunConvert(); });
  s.convert->add_option("in", s.in, TrajectoriesHelp())->required();
  s.convert->add_option("out", s.out, "output file (format from the extension or --to)")->required();
  AddTrajectoryInput(s.convert, &s.input);
  s.convert->add_option("--to", s.to, "output format: auto (from OUT's extension) | csv | tsv | hdf5 (Minari's episode layout, one "
                "file) | minari (a Minari >= 0.5 dataset directory: OUT/data/metadata.json + main_data.hdf5) "
                "| d4rl | npz | jsonl")
      ->capture_default_str();
  s.convert->add_option("--num-states", s.num_states, "|S| (0 = from the file or max id + 1)")
      ->check(CLI::NonNegativeNumber);
  s.convert->add_option("--num-actions", s.num_actions, "|A| (0 = from the file or max id + 1)")
      ->check(CLI::NonNegativeNumber);
  s.convert->add_option("--gamma", s.gamma, "discount stored where the format has room (0 = the file's or 0.99)");
  s.convert->add_flag("--quiet", s.quiet, "print nothing on success");

  CLI::App* datasets = app.add_subcommand("datasets", "List, show or delete the server's datasets");
  datasets->require_subcommand(1);
  s.ds_list = s.Runs(datasets->add_subcommand("list", "List every dataset (header line, or --json)"),
                     [&s] { return s.RunDatasetsList(); });
  s.ds_show = s.Runs(datasets->add_subcommand("show", "Show one dataset"),
                     [&s] { return s.RunDatasetsShow(); });
  s.ds_delete = s.Runs(
      datasets->add_subcommand("delete", "Delete a dataset (refused while queued or running jobs use it)"),
      [&s] { return s.RunDelete(/*dataset=*/true); });
  for (CLI::App* sub : {s.ds_list, s.ds_show, s.ds_delete}) AddRemoteFlags(sub, &s.remote);
  for (CLI::App* sub : {s.ds_list, s.ds_show}) sub->add_flag("--json", s.json, "print JSON");
  for (CLI::App* sub : {s.ds_show, s.ds_delete}) sub->add_option("id,--dataset", s.id, "dataset id")->required();

  CLI::App* jobs = app.add_subcommand("jobs", "Manage the server's jobs");
  jobs->require_subcommand(1);
  s.job_delete = s.Runs(
      jobs->add_subcommand("delete", "Delete a finished job (cancel a queued or running one first)"),
      [&s] { return s.RunDelete(/*dataset=*/false); });
  AddRemoteFlags(s.job_delete, &s.remote);
  s.job_delete->add_option("id,--job", s.id, "job id")->required();
  return state;
}


}  // namespace crirl::cli
